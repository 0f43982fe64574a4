//! Round trips through every format, determinism, dispatch by extension, and bad input.

use glam::Vec3;
use std::path::Path;
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_io::*;

/// Strands of varied lengths, including an empty and a single-point strand.
fn sample_strands() -> StrandSet {
    let mut s = StrandSet::new();
    for i in 0..6 {
        let n = [5, 0, 1, 2, 13, 100][i];
        let pts: Vec<Vec3> = (0..n)
            .map(|j| {
                let t = j as f32 / 7.0;
                Vec3::new(0.03 * (i as f32) + 0.01 * t.sin(), 1.75 - 0.013 * j as f32, 0.1 / 3.0 * t.cos())
            })
            .collect();
        s.push_strand(&pts);
    }
    s
}

fn sample_groom() -> Groom {
    let s = sample_strands();
    let n = s.num_strands();
    let mut g = Groom::new(s);
    g.colors = Some(StrandColors {
        rgb: (0..n).map(|i| [0.1 * i as f32, 0.05, 1.0 / (i as f32 + 3.0)]).collect(),
        space: ColorSpace::Linear,
    });
    g.widths = Some((0..n).map(|i| 5e-5 + 1e-6 * i as f32).collect());
    g.root_uv = Some((0..n).map(|i| [i as f32 / 7.0, 0.25 + i as f32 / 11.0]).collect());
    g
}

/// The strands with at least two points (what OBJ and USD can carry).
fn long_only(s: &StrandSet) -> StrandSet {
    s.filter(|_, p| p.len() >= 2)
}

fn tetra() -> TriMesh {
    TriMesh::new(
        vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(0.0, 0.0, 1.0 / 3.0)],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

#[test]
fn data_round_trip_through_files_is_exact_and_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let s = sample_strands();
    let p = dir.path().join("hair.data");
    write_strands(&p, &s).unwrap();
    let first = std::fs::read(&p).unwrap();
    assert_eq!(read_strands(&p).unwrap(), s);
    write_strands(&p, &s).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), first);
}

#[test]
fn ply_groom_round_trip_keeps_empties_and_attributes() {
    let g = sample_groom();
    let bytes = ply::encode_groom(&g, "t.ply").unwrap();
    let back = ply::parse_groom(&bytes, "t.ply").unwrap();
    assert_eq!(back, g);
    assert_eq!(back.strands.offsets(), g.strands.offsets());
    assert_eq!(ply::encode_groom(&back, "t.ply").unwrap(), bytes);
    // sRGB colours are stored linear and come back linear, equal after conversion.
    let mut srgb = g.clone();
    srgb.colors = Some(StrandColors { rgb: vec![[0.5, 0.25, 1.0]; 6], space: ColorSpace::Srgb });
    let back = ply::parse_groom(&ply::encode_groom(&srgb, "t").unwrap(), "t").unwrap();
    let c = back.colors.unwrap();
    assert_eq!(c.space, ColorSpace::Linear);
    assert!((c.rgb[0][0] - srgb_to_linear(0.5)).abs() < 1e-7);
}

#[test]
fn ply_strands_from_edges_of_other_writers() {
    // No strand element: strands come from consecutive edges; an ascii body, CRLF header,
    // comments, double coordinates and an unknown element.
    let text = "ply\r\nformat ascii 1.0\r\ncomment from elsewhere\r\nelement vertex 5\r\nproperty double x\r\n\
                property double y\r\nproperty double z\r\nproperty float thickness\r\nelement edge 3\r\n\
                property int vertex1\r\nproperty int vertex2\r\nelement extra 2\r\nproperty list uchar int stuff\r\n\
                end_header\r\n0 1 0 1\n0 0.5 0 1\n0 0 0 1\n1 1 0 1\n1 0 0 1\n0 1\n1 2\n3 4\n2 7 8\n0\n";
    let s = ply::parse_strands(text.as_bytes(), "t").unwrap();
    assert_eq!(s.offsets(), &[0, 3, 5]);
    assert_eq!(s.strand(1), &[Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 0.0, 0.0)]);
    // The same through binary with our writer, edges only (empty strands are lost there).
    let bytes = ply::encode_strands(&s, "t").unwrap();
    assert_eq!(ply::parse_strands(&bytes, "t").unwrap(), s);
}

#[test]
fn ply_mesh_round_trip_with_extras() {
    let m = tetra();
    let normals = m.vertex_normals();
    let colors = vec![[1.0, 0.0, 0.5], [0.2, 0.4, 0.6], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
    let strand_id = vec![0.0, 1.0, 2.0, 3.5];
    let extras = MeshExtras {
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &colors, space: ColorSpace::Srgb }),
        attributes: vec![VertexAttribute { name: "strand_id", values: &strand_id }],
        face_groups: None,
    };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.ply");
    write_mesh(&p, &m, &extras).unwrap();
    let back = read_mesh(&p).unwrap();
    assert_eq!(back.mesh, m);
    assert_eq!(back.normals.as_deref(), Some(normals.as_slice()));
    for (a, b) in back.colors.unwrap().iter().zip(&colors) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= 0.5 / 255.0 + 1e-6, "{a:?} {b:?}");
        }
    }
    assert_eq!(back.attributes, vec![("strand_id".to_string(), strand_id)]);
    assert!(back.mesh.is_closed_consistent());
}

#[test]
fn ply_polygons_are_fan_triangulated_and_index_types_vary() {
    let text = "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
                property uchar red\nproperty uchar green\nproperty uchar blue\n\
                element face 2\nproperty list uint8 uint32 vertex_index\nend_header\n\
                0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 1 1 1\n2 2 2 0 0 0\n4 0 1 2 3\n3 1 4 2\n";
    let m = ply::parse_mesh(text.as_bytes(), "t").unwrap();
    assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [1, 4, 2]]);
    let c = m.colors.unwrap();
    assert_eq!(c[0], [1.0, 0.0, 0.0]);
    // uchar 1 is 1/255, not full intensity.
    assert!((c[3][0] - 1.0 / 255.0).abs() < 1e-7);
}

fn ply_err(bytes: &[u8]) -> String {
    let a = ply::parse_strands(bytes, "bad.ply").map(|_| ()).unwrap_err().to_string();
    let _ = ply::parse_mesh(bytes, "bad.ply"); // must not panic either
    assert!(a.starts_with("bad.ply: "), "{a}");
    a
}

#[test]
fn ply_bad_input_is_reported_with_location() {
    let bytes = ply::encode_groom(&sample_groom(), "t").unwrap();
    for cut in 0..bytes.len() {
        assert!(ply::parse_groom(&bytes[..cut], "t").is_err(), "cut at {cut}");
    }
    // Big endian is named as unsupported.
    let be = "ply\nformat binary_big_endian 1.0\nelement vertex 0\nproperty float x\nend_header\n";
    let e = ply_err(be.as_bytes());
    assert!(e.contains("line 2") && e.contains("unsupported") && e.contains("big_endian"), "{e}");
    // An absurd element count is refused before allocating.
    let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\nproperty float x\n\
                property float y\nproperty float z\nend_header\n\0\0\0\0";
    let e = ply_err(huge.as_bytes());
    assert!(e.contains("line 3") && e.contains("only 4 remain"), "{e}");
    // Edge index past the vertices.
    let bad_edge = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n\
                    element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n0 0 0\n1 1 1\n0 2\n";
    let e = ply_err(bad_edge.as_bytes());
    assert!(e.contains("edge 0") && e.contains("below 2"), "{e}");
    // Non-finite coordinates.
    let nan = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n\
               element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n0 nan 0\n1 1 1\n0 1\n";
    let e = ply_err(nan.as_bytes());
    assert!(e.contains("vertex 0") && e.contains("not finite"), "{e}");
    // Trailing garbage after a complete body.
    let mut extra = bytes.clone();
    extra.extend_from_slice(b"\x01\x02");
    let e = ply_err(&extra);
    assert!(e.contains(&format!("byte {}", bytes.len())) && e.contains("2 unexpected bytes"), "{e}");
    // A list longer than the file.
    let long_list = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n";
    let mut b = long_list.to_vec();
    b.extend_from_slice(&[0u8; 36]);
    b.extend_from_slice(&u32::MAX.to_le_bytes());
    let e = ply::parse_mesh(&b, "bad.ply").unwrap_err().to_string();
    assert!(e.contains("runs past the end"), "{e}");
    // Not a PLY at all; header without end.
    assert!(ply_err(b"OFF\n").contains("not a PLY"));
    assert!(ply_err(b"ply\nformat ascii 1.0\n").contains("end_header"));
    // Vertices but nothing that says where strands split.
    let pts_only = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
    assert!(ply_err(pts_only.as_bytes()).contains("cannot be told apart"));
}

#[test]
fn obj_strand_round_trip_drops_only_short_strands() {
    let s = sample_strands();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("h.obj");
    write_strands(&p, &s).unwrap();
    let back = read_strands(&p).unwrap();
    assert_eq!(back, long_only(&s));
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("2 of 6 strands had < 2 points"));
    assert!(text.lines().any(|l| l == "l 1 2 3 4 5"), "{text}");
}

#[test]
fn obj_mesh_round_trip_with_colours_normals_and_groups() {
    let m = tetra();
    let normals = m.vertex_normals();
    let colors = vec![[1.0, 0.5, 0.25], [0.0, 0.1, 0.2], [0.3, 0.3, 0.3], [0.9, 0.8, 0.7]];
    let names = vec!["scalp".to_string(), "face".to_string()];
    let groups = vec![0, 0, 1, 0];
    let extras = MeshExtras {
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &colors, space: ColorSpace::Srgb }),
        attributes: vec![],
        face_groups: Some(FaceGroups { names: &names, face_group: &groups }),
    };
    let bytes = obj::encode_mesh(&m, &extras, "t").unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.contains("v 0 0 0.33333334 0.9 0.8 0.7\n") && text.contains("g scalp\nf 1//1 3//3 2//2\n"), "{text}");
    let back = obj::parse_mesh(&bytes, "t").unwrap();
    assert_eq!(back.mesh, m);
    assert_eq!(back.normals.as_deref(), Some(normals.as_slice()));
    assert_eq!(back.colors.as_deref(), Some(colors.as_slice()));
    assert_eq!(back.group_names, names);
    assert_eq!(back.face_groups.as_deref(), Some(groups.as_slice()));
    assert_eq!(obj::encode_mesh(&back.mesh, &back.extras(), "t").unwrap(), bytes);
}

#[test]
fn obj_reader_handles_common_variations() {
    let text = "# c\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
                usemtl m\ns off\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -4 -2 -1\nl 1 2 3\n";
    let m = obj::parse_mesh(text.as_bytes(), "t").unwrap();
    assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    assert!(m.normals.is_none(), "vertex 4's normal is not given by every corner");
    assert!(m.face_groups.is_none());
    let s = obj::parse_strands(text.as_bytes(), "t").unwrap();
    assert_eq!(s.offsets(), &[0, 3]);
}

#[test]
fn obj_bad_input_names_the_line() {
    let e = obj::parse_strands(b"v 0 0 0\nv 1 1 1\nl 1 3\n", "bad.obj").unwrap_err().to_string();
    assert!(e.starts_with("bad.obj: line 3:") && e.contains("out of range"), "{e}");
    let e = obj::parse_mesh(b"v 0 0 0\nv 1 inf 1\n", "bad.obj").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("not finite"), "{e}");
    let e = obj::parse_mesh(b"v 0 0\n", "bad.obj").unwrap_err().to_string();
    assert!(e.contains("line 1") && e.contains("3 to 7"), "{e}");
    let e = obj::parse_mesh(b"v 0 0 0\nf 1 1\n", "bad.obj").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("corners"), "{e}");
    assert!(obj::parse_mesh(&[0xff, 0xfe], "bad.obj").unwrap_err().to_string().contains("UTF-8"));
}

#[test]
fn usda_round_trip_of_groom() {
    let g = sample_groom();
    let bytes = usda::encode_groom(&g, &UsdOptions::default(), "t.usda").unwrap();
    let back = usda::parse_groom(&bytes, "t.usda").unwrap();
    // USD cannot hold strands with < 2 points: they are dropped with their attributes.
    let want = g.filter(|i| g.strands.strand_len(i) >= 2);
    assert_eq!(back, want);
    assert_eq!(usda::encode_groom(&back, &UsdOptions::default(), "t").unwrap(), bytes);
    let text = String::from_utf8(bytes).unwrap();
    for needle in [
        "upAxis = \"Y\"",
        "metersPerUnit = 1",
        "defaultPrim = \"Avatar\"",
        "uniform token type = \"linear\"",
        "texCoord2f[] primvars:st",
        "color3f[] primvars:displayColor",
    ] {
        assert!(text.contains(needle), "{needle}");
    }
    // Without widths a constant default is written and nothing comes back.
    let bare = Groom::new(sample_strands());
    let text = String::from_utf8(usda::encode_groom(&bare, &UsdOptions::default(), "t").unwrap()).unwrap();
    assert!(text.contains("float[] widths = [0.00007] (\n            interpolation = \"constant\""), "{text}");
    assert_eq!(usda::parse_groom(text.as_bytes(), "t").unwrap(), Groom::new(long_only(&sample_strands())));
}

#[test]
fn usda_converts_srgb_colours_to_linear() {
    let mut s = StrandSet::new();
    s.push_strand(&[Vec3::ZERO, Vec3::Y]);
    let mut g = Groom::new(s);
    g.colors = Some(StrandColors { rgb: vec![[0.5, 1.0, 0.0]], space: ColorSpace::Srgb });
    let back = usda::parse_groom(&usda::encode_groom(&g, &UsdOptions::default(), "t").unwrap(), "t").unwrap();
    let c = back.colors.unwrap();
    assert_eq!(c.space, ColorSpace::Linear);
    assert!((c.rgb[0][0] - 0.21404114).abs() < 1e-6 && c.rgb[0][1] == 1.0 && c.rgb[0][2] == 0.0);
}

#[test]
fn usda_scene_holds_head_and_hair() {
    let m = tetra();
    let normals = m.vertex_normals();
    let colors = vec![[0.8, 0.6, 0.5]; 4];
    let head = UsdMesh {
        name: "Head",
        mesh: &m,
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &colors, space: ColorSpace::Srgb }),
    };
    let g = sample_groom();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("avatar.usda");
    write_usda_scene(&p, Some(&head), Some(&g), &UsdOptions::default()).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("def Mesh \"Head\"") && text.contains("int[] faceVertexIndices = [0, 2, 1, 0, 1, 3"));
    assert!(text.contains(&format!("({}, ", fmt::f32_str(srgb_to_linear(0.8)))));
    assert_eq!(read_groom(&p).unwrap(), g.filter(|i| g.strands.strand_len(i) >= 2));
    let bad = UsdMesh { name: "1head", ..head.clone() };
    assert!(usda::encode_scene(Some(&bad), None, &UsdOptions::default(), "t")
        .unwrap_err()
        .to_string()
        .contains("prim name"));
    assert!(write_usda_scene(dir.path().join("a.obj"), None, Some(&g), &UsdOptions::default()).is_err());
}

#[test]
fn usda_bad_input() {
    let e = usda::parse_groom(b"hello", "bad.usda").unwrap_err().to_string();
    assert!(e.contains("bad.usda") && e.contains("#usda"), "{e}");
    let t = "#usda 1.0\ndef BasisCurves \"H\"\n{\n int[] curveVertexCounts = [2, 3]\n point3f[] points = [(0, 0, 0), (1, 1, 1)]\n}\n";
    let e = usda::parse_groom(t.as_bytes(), "bad.usda").unwrap_err().to_string();
    assert!(e.contains("line 4") && e.contains("curve 1"), "{e}");
    let t = "#usda 1.0\ndef BasisCurves \"H\"\n{\n int[] curveVertexCounts = [2]\n point3f[] points = [(0, 0, 0), (1, nan, 1)]\n}\n";
    assert!(usda::parse_groom(t.as_bytes(), "bad.usda").unwrap_err().to_string().contains("not finite"));
    assert!(usda::parse_groom(b"#usda 1.0\ndef BasisCurves \"H\"\n{\n", "b").is_err());
}

#[test]
fn dispatch_by_extension_and_path_errors() {
    let dir = tempfile::tempdir().unwrap();
    let s = sample_strands();
    let e = write_strands(dir.path().join("h.fbx"), &s).unwrap_err().to_string();
    assert!(e.contains("h.fbx") && e.contains(STRAND_EXTENSIONS), "{e}");
    let e = write_mesh(dir.path().join("m.data"), &tetra(), &MeshExtras::default()).unwrap_err().to_string();
    assert!(e.contains("m.data") && e.contains(MESH_EXTENSIONS), "{e}");
    let missing = dir.path().join("nope.data");
    let e = read_strands(&missing).unwrap_err().to_string();
    assert!(e.contains("nope.data"), "{e}");
    // Extension case does not matter.
    write_strands(dir.path().join("UP.DATA"), &s).unwrap();
    assert_eq!(read_strands(dir.path().join("UP.DATA")).unwrap(), s);
    // A failed write (non-finite point) leaves no file behind, not even a temp one.
    let mut bad = s.clone();
    bad.points_mut()[3].y = f32::NAN;
    for ext in ["data", "ply", "obj", "usda"] {
        let p = dir.path().join(format!("bad.{ext}"));
        let e = write_strands(&p, &bad).unwrap_err().to_string();
        assert!(e.contains("strand 0, point 3"), "{ext}: {e}");
        assert!(!p.exists());
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn every_format_round_trips_through_every_other() {
    // .data → X → .data keeps everything X can carry.
    let dir = tempfile::tempdir().unwrap();
    let s = sample_strands();
    for ext in ["data", "ply", "obj", "usda"] {
        let p = dir.path().join(format!("h.{ext}"));
        write_strands(&p, &s).unwrap();
        let back = read_strands(&p).unwrap();
        let want = if matches!(ext, "obj" | "usda") { long_only(&s) } else { s.clone() };
        assert_eq!(back, want, "{ext}");
    }
    assert!(Path::new(&dir.path().join("h.usda")).exists());
}

#[test]
fn groom_validation_catches_mismatched_attributes() {
    let mut g = sample_groom();
    g.widths = Some(vec![1.0]);
    let e = write_groom(tempfile::tempdir().unwrap().path().join("g.ply"), &g).unwrap_err().to_string();
    assert!(e.contains("widths has 1 entries but there are 6 strands"), "{e}");
}
