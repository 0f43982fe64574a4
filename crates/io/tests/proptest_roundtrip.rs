//! Property tests: random strand sets survive `.data` and PLY round trips bit for bit, and
//! arbitrary or mutated bytes never make a reader panic.

use glam::Vec3;
use proptest::prelude::*;
use strandhead_geom::StrandSet;
use strandhead_io::*;

fn finite() -> impl Strategy<Value = f32> {
    prop_oneof![-10.0f32..10.0, any::<f32>().prop_filter("finite", |v| v.is_finite())]
}

fn strands() -> impl Strategy<Value = StrandSet> {
    prop::collection::vec(prop::collection::vec((finite(), finite(), finite()), 0..12), 0..20).prop_map(|v| {
        let mut s = StrandSet::new();
        for strand in v {
            s.push_strand_iter(strand.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)));
        }
        s
    })
}

fn groom() -> impl Strategy<Value = Groom> {
    (strands(), any::<bool>(), any::<bool>(), any::<bool>(), 0.0f32..1.0).prop_map(|(s, c, w, uv, x)| {
        let n = s.num_strands();
        let mut g = Groom::new(s);
        if c {
            g.colors = Some(StrandColors {
                rgb: (0..n).map(|i| [x, i as f32 * 0.01, 1.0 - x]).collect(),
                space: ColorSpace::Linear,
            });
        }
        if w {
            g.widths = Some((0..n).map(|i| x * 1e-4 + i as f32 * 1e-6).collect());
        }
        if uv {
            g.root_uv = Some((0..n).map(|i| [x, i as f32]).collect());
        }
        g
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn data_round_trip(s in strands()) {
        let bytes = data::encode(&s, "p").unwrap();
        prop_assert_eq!(data::parse(&bytes, "p").unwrap(), s);
    }

    #[test]
    fn ply_round_trip(g in groom()) {
        let bytes = ply::encode_groom(&g, "p").unwrap();
        prop_assert_eq!(ply::parse_groom(&bytes, "p").unwrap(), g);
    }

    #[test]
    fn obj_and_usda_round_trip_long_strands(s in strands()) {
        let want = s.filter(|_, p| p.len() >= 2);
        prop_assert_eq!(obj::parse_strands(&obj::encode_strands(&s, "p").unwrap(), "p").unwrap(), want.clone());
        let u = usda::encode_groom(&Groom::new(s), &UsdOptions::default(), "p").unwrap();
        prop_assert_eq!(usda::parse_strands(&u, "p").unwrap(), want);
    }

    #[test]
    fn mutated_files_never_panic(g in groom(), flips in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        for bytes in [data::encode(&g.strands, "p").unwrap(), ply::encode_groom(&g, "p").unwrap()] {
            let mut b = bytes.clone();
            for &(i, v) in &flips {
                let k = i % b.len();
                b[k] = v;
            }
            let _ = data::parse(&b, "p");
            let _ = ply::parse_groom(&b, "p");
            let _ = ply::parse_mesh(&b, "p");
            let _ = obj::parse_mesh(&b, "p");
            let _ = usda::parse_groom(&b, "p");
        }
    }

    #[test]
    fn random_bytes_never_panic(b in prop::collection::vec(any::<u8>(), 0..300)) {
        let _ = data::parse(&b, "p");
        let _ = ply::parse_groom(&b, "p");
        let mut with_header = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        with_header.extend_from_slice(&b);
        let _ = ply::parse_mesh(&with_header, "p");
        let _ = obj::parse_strands(&b, "p");
        let _ = usda::parse_groom(&b, "p");
    }
}
