//! Alembic groom round trips through our own reader, and bad input.

use glam::Vec3;
use strandhead_geom::StrandSet;
use strandhead_io::alembic::{encode_groups, parse_groups, AbcOptions, GroomGroup};
use strandhead_io::*;

fn strands(n: usize, y0: f32, seed: f32) -> StrandSet {
    let mut s = StrandSet::new();
    for i in 0..n {
        let len = [2usize, 9, 1, 32, 0][i % 5];
        s.push_strand_iter((0..len).map(|j| {
            let t = j as f32;
            Vec3::new(0.003 * i as f32 + seed, y0 - 0.004 * t, 0.05 + 0.001 * (t + seed).sin())
        }));
    }
    s
}

fn groups() -> Vec<GroomGroup> {
    let scalp = strands(50, 1.75, 0.0);
    let n = scalp.num_strands();
    let mut g = Groom::new(scalp);
    g.colors =
        Some(StrandColors { rgb: (0..n).map(|i| [0.5, 0.01 * i as f32, 0.1]).collect(), space: ColorSpace::Srgb });
    g.widths = Some((0..n).map(|i| 6e-5 + 1e-7 * i as f32).collect());
    g.root_uv = Some((0..n).map(|i| [i as f32 / n as f32, 0.25]).collect());
    let brows = Groom::new(strands(10, 1.62, 0.3));
    vec![
        GroomGroup { name: "scalp".into(), groom: g, guides: Some(strands(7, 1.76, 0.1)) },
        GroomGroup { name: "eyebrows".into(), groom: brows, guides: None },
    ]
}

fn kept(s: &StrandSet) -> StrandSet {
    s.filter(|_, p| p.len() >= 2)
}

fn close(a: &StrandSet, b: &StrandSet) -> bool {
    a.offsets() == b.offsets() && a.points().iter().zip(b.points()).all(|(p, q)| (*p - *q).length() < 1e-6)
}

#[test]
fn groups_guides_and_attributes_round_trip() {
    let gs = groups();
    let opts = AbcOptions::default();
    let bytes = encode_groups(&gs, &opts, "t.abc").unwrap();
    assert_eq!(&bytes[..5], b"Ogawa");
    assert_eq!(encode_groups(&gs, &opts, "t.abc").unwrap(), bytes, "same input, same bytes");
    let back = parse_groups(&bytes, &opts, "t.abc").unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!((back[0].name.as_str(), back[1].name.as_str()), ("scalp", "eyebrows"));
    let src = &gs[0].groom;
    let keep: Vec<usize> = (0..src.strands.num_strands()).filter(|&i| src.strands.strand_len(i) >= 2).collect();
    let b = &back[0].groom;
    assert!(close(&b.strands, &kept(&src.strands)));
    assert!(close(back[0].guides.as_ref().unwrap(), &kept(gs[0].guides.as_ref().unwrap())));
    assert!(back[1].guides.is_none());
    assert!(close(&back[1].groom.strands, &kept(&gs[1].groom.strands)));
    let want_lin = src.colors.as_ref().unwrap().to_space(ColorSpace::Linear);
    let got = b.colors.as_ref().unwrap();
    assert_eq!(got.space, ColorSpace::Linear);
    for (k, &i) in keep.iter().enumerate() {
        assert!((0..3).all(|c| (got.rgb[k][c] - want_lin[i][c]).abs() < 1e-6));
        assert!((b.widths.as_ref().unwrap()[k] - src.widths.as_ref().unwrap()[i]).abs() < 1e-10);
        assert_eq!(b.root_uv.as_ref().unwrap()[k], src.root_uv.as_ref().unwrap()[i]);
    }
    // Without per-strand widths the default width is written for every strand.
    let w = back[1].groom.widths.as_ref().unwrap();
    assert!(w.iter().all(|&x| (x - opts.default_width).abs() < 1e-10), "{:?}", &w[..3]);
}

#[test]
fn units_scale_positions_and_the_file_is_in_centimetres_by_default() {
    let gs = groups();
    let cm = encode_groups(&gs, &AbcOptions::default(), "cm").unwrap();
    let m_opts = AbcOptions { units_per_metre: 1.0, ..Default::default() };
    let m = encode_groups(&gs, &m_opts, "m").unwrap();
    // Read the metre file as if it were centimetres: everything comes back 100x smaller.
    let wrong = parse_groups(&m, &AbcOptions::default(), "m").unwrap();
    let right = parse_groups(&cm, &AbcOptions::default(), "cm").unwrap();
    let (a, b) = (wrong[0].groom.strands.points()[0], right[0].groom.strands.points()[0]);
    assert!((a * 100.0 - b).length() < 1e-6, "{a} {b}");
}

#[test]
fn write_and_read_through_paths_and_the_extension_dispatch() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("hair.abc");
    write_abc_groups(&p, &groups(), &AbcOptions::default()).unwrap();
    assert_eq!(read_abc_groups(&p, &AbcOptions::default()).unwrap().len(), 2);
    // read_groom concatenates the render strands of all groups, guides left out.
    let all = read_groom(&p).unwrap();
    let gs = groups();
    assert_eq!(
        all.strands.num_strands(),
        kept(&gs[0].groom.strands).num_strands() + kept(&gs[1].groom.strands).num_strands()
    );
    let q = dir.path().join("plain.abc");
    write_strands(&q, &gs[1].groom.strands).unwrap();
    assert!(close(&read_strands(&q).unwrap(), &kept(&gs[1].groom.strands)));
    let e = write_abc_groups(dir.path().join("x.usda"), &gs, &AbcOptions::default()).unwrap_err();
    assert!(e.to_string().contains("supported: .abc"), "{e}");
}

#[test]
fn bad_groups_are_refused_naming_the_file() {
    let mut gs = groups();
    gs[1].name = "eye brows".into();
    let e = encode_groups(&gs, &AbcOptions::default(), "out.abc").unwrap_err().to_string();
    assert!(e.contains("out.abc") && e.contains("eye brows"), "{e}");
    let mut gs = groups();
    gs[1].name = "scalp".into();
    assert!(encode_groups(&gs, &AbcOptions::default(), "o").unwrap_err().to_string().contains("two hair groups"));
    let mut gs = groups();
    gs[0].groom.widths.as_mut().unwrap().pop();
    assert!(encode_groups(&gs, &AbcOptions::default(), "o").unwrap_err().to_string().contains("widths"));
    let bad = AbcOptions { units_per_metre: 0.0, ..Default::default() };
    assert!(encode_groups(&groups(), &bad, "o").is_err());
}

#[test]
fn truncated_and_corrupted_files_give_errors_not_panics() {
    let bytes = encode_groups(&groups(), &AbcOptions::default(), "t").unwrap();
    let opts = AbcOptions::default();
    for cut in (0..bytes.len()).step_by(97) {
        let r = parse_groups(&bytes[..cut], &opts, "cut.abc");
        if let Err(e) = r {
            assert!(e.to_string().starts_with("cut.abc"), "{e}");
        }
    }
    // Flip bytes all over the file: every result is Ok or a named error.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..400 {
        let mut b = bytes.clone();
        for _ in 0..4 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let i = (state % b.len() as u64) as usize;
            b[i] ^= (state >> 32) as u8 | 1;
        }
        let _ = parse_groups(&b, &opts, "flip.abc");
    }
    let e = parse_groups(b"not alembic at all", &opts, "x.abc").unwrap_err().to_string();
    assert!(e.contains("x.abc") && e.contains("Ogawa"), "{e}");
}
