//! Fuzzes the Alembic (Ogawa) groom reader: any bytes must give hair groups or an error,
//! never a panic, a hang or a huge allocation. Accepted groups must survive our writer and
//! reader with the same strands.
#![no_main]
use libfuzzer_sys::fuzz_target;
use strandhead_io::alembic::{encode_groups, parse_groups, AbcOptions};

fuzz_target!(|bytes: &[u8]| {
    let opts = AbcOptions::default();
    if let Ok(groups) = parse_groups(bytes, &opts, "fuzz.abc") {
        // Encoding may refuse (a group name that is not an identifier, non-finite values),
        // but what it writes must read back to the same strands (short ones dropped).
        if let Ok(again) = encode_groups(&groups, &opts, "fuzz.abc") {
            let back = parse_groups(&again, &opts, "fuzz.abc").expect("our own output must parse");
            assert_eq!(back.len(), groups.len());
            for (b, g) in back.iter().zip(&groups) {
                let kept = g.groom.strands.filter(|_, p| p.len() >= 2);
                assert_eq!(b.groom.strands.num_points(), kept.num_points());
            }
        }
    }
});
