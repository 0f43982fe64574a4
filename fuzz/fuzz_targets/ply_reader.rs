//! Fuzzes the PLY readers (strands and meshes, ascii and binary bodies): any bytes must
//! give a result or an error, never a panic, a hang or a huge allocation. Accepted strands
//! must survive our writer and reader unchanged.
#![no_main]
use libfuzzer_sys::fuzz_target;
use strandhead_io::ply;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(groom) = ply::parse_groom(bytes, "fuzz.ply") {
        // Encoding may refuse (an sRGB colour too large to convert to linear), but what
        // it writes must read back to the same strands.
        if let Ok(again) = ply::encode_groom(&groom, "fuzz.ply") {
            let back = ply::parse_groom(&again, "fuzz.ply").expect("our own output must parse");
            assert_eq!(back.strands, groom.strands);
        }
    }
    if let Ok(mesh) = ply::parse_mesh(bytes, "fuzz.ply") {
        let n = mesh.mesh.positions.len() as u32;
        assert!(mesh.mesh.faces.iter().flatten().all(|&i| i < n), "face index past the vertices");
    }
});
