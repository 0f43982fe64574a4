//! Issue 9 "what it must show", on real heads from the MakeHuman assets and grown guides
//! (a few hundred strands so the run stays short).

use glam::Vec3;
use std::sync::OnceLock;
use strandhead_edit::*;
use strandhead_geom::StrandSet;
use strandhead_hair::{grow_guides, metrics, GrowOptions};
use strandhead_head::{Assets, Head};
use strandhead_spec::{parse_prompt, Spec};

fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| Assets::locate_or_fetch(None).expect("head assets"))
}

fn head_for(spec: &Spec) -> Head {
    Head::build(&spec.head, assets()).expect("head")
}

struct Case {
    spec: Spec,
    head: Head,
    groom: Groom,
}

fn case(prompt: &str, guides: usize) -> Case {
    let spec = parse_prompt(prompt).unwrap();
    let head = head_for(&spec);
    let g = grow_guides(&head, &spec.hair, &GrowOptions { guides, points: 100, seed: 3 }).unwrap();
    let groom = Groom::new(&head, g.strands, spec.hair.color.clone());
    Case { spec, head, groom }
}

fn long_case() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| case("a woman with long straight dark brown hair", 300))
}

fn roots(s: &StrandSet) -> Vec<Vec3> {
    (0..s.num_strands()).filter_map(|i| s.root(i)).collect()
}

fn inside(head: &Head, s: &StrandSet) -> usize {
    s.points().iter().filter(|p| head.sdf.value(**p) < metrics::INSIDE_HEAD_M).count()
}

#[test]
fn cut_leaves_no_strand_longer_than_the_cut() {
    let c = long_case();
    let mut g = c.groom.clone();
    assert!(g.strands.lengths().iter().any(|&l| l > 0.3), "test needs long hair");
    let r = apply(
        &c.head,
        &mut g,
        &Edit { op: Op::Cut { max_length_m: 0.1 }, region: Region::All },
        &EditOptions::default(),
    )
    .unwrap();
    let longest = g.strands.lengths().into_iter().fold(0.0f32, f32::max);
    assert!(longest <= 0.1 + 1e-4, "longest {longest}");
    assert_eq!(roots(&g.strands), roots(&c.groom.strands));
    assert_eq!(inside(&c.head, &g.strands), 0);
    assert_eq!(g.strands.uniform_points(), Some(100));
    assert!(r.mean_length_after_m < r.mean_length_before_m);
}

#[test]
fn region_restricts_the_edit() {
    let c = long_case();
    let mut g = c.groom.clone();
    let back = g.select(&c.head, Region::Back);
    assert!(!back.is_empty() && back.len() < g.strands.num_strands());
    apply(&c.head, &mut g, &Edit { op: Op::Cut { max_length_m: 0.15 }, region: Region::Back }, &EditOptions::default())
        .unwrap();
    for i in 0..g.strands.num_strands() {
        if back.contains(&i) {
            assert!(g.strands.strand_length(i) <= 0.15 + 1e-4);
        } else {
            assert_eq!(g.strands.strand(i), c.groom.strands.strand(i), "strand {i} outside the region changed");
        }
    }
}

#[test]
fn curl_reaches_target_with_roots_unmoved() {
    let c = case("a man with medium length straight black hair", 120);
    let mut g = c.groom.clone();
    let before = strandhead_geom::c_mean(&g.strands);
    let r =
        apply(&c.head, &mut g, &Edit { op: Op::Curl { c_target: 0.2 }, region: Region::All }, &EditOptions::default())
            .unwrap();
    let after = strandhead_geom::c_mean(&g.strands);
    assert!(before < 0.1, "{before}");
    assert!((after - 0.2).abs() <= 0.3 * 0.2, "C_mean {before} → {after}");
    eprintln!("curl: C_mean {before} → {after}");
    assert_eq!(roots(&g.strands), roots(&c.groom.strands));
    assert_eq!(inside(&c.head, &g.strands), 0);
    let uv = root_uv_of(&g);
    let m = metrics::measure(&c.head, &g.strands, &uv, &c.spec.hair);
    assert!(m.cs_ori >= 0.9, "CS_ori {}", m.cs_ori);
    assert_eq!(r.c_mean_after, after);
    // And back: straighten.
    apply(&c.head, &mut g, &Edit { op: Op::Straighten, region: Region::All }, &EditOptions::default()).unwrap();
    let straight = strandhead_geom::c_mean(&g.strands);
    eprintln!("straighten: C_mean {after} → {straight}");
    assert!((straight - STRAIGHT_C).abs() <= 0.3 * STRAIGHT_C, "straighten {after} → {straight}");
    assert_eq!(roots(&g.strands), roots(&c.groom.strands));
}

fn root_uv_of(g: &Groom) -> Vec<glam::Vec2> {
    g.root_uv.clone()
}

#[test]
fn recolor_changes_only_colours() {
    let c = long_case();
    let mut g = c.groom.clone();
    apply(
        &c.head,
        &mut g,
        &Edit { op: Op::Recolor(parse_color("platinum blonde").unwrap()), region: Region::All },
        &EditOptions::default(),
    )
    .unwrap();
    assert_eq!(g.strands, c.groom.strands);
    assert_eq!(g.root_uv, c.groom.root_uv);
    assert_ne!(g.color, c.groom.color);
    assert_eq!(g.color.name, "platinum blonde");
    let hex = parse_color("#ff00aa").unwrap();
    assert!(hex.tint_srgb.is_some(), "a magenta must be a dye");
    assert!(parse_color("#12345").is_err() && parse_color("plaid").is_err());
}

#[test]
fn thin_densify_scale_comb_keep_constraints() {
    let c = long_case();
    let n = c.groom.strands.num_strands();
    let mut g = c.groom.clone();
    let o = EditOptions::default();
    apply(&c.head, &mut g, &Edit { op: Op::Thin { fraction: 0.5 }, region: Region::All }, &o).unwrap();
    assert_eq!(g.strands.num_strands(), n - (n as f32 * 0.5).round() as usize);
    assert_eq!(g.root_uv.len(), g.strands.num_strands());
    let r = apply(&c.head, &mut g, &Edit { op: Op::Densify { count: 40 }, region: Region::All }, &o).unwrap();
    assert_eq!(r.strands_after, r.strands_before + 40);
    let uv = g.root_uv.clone();
    let m = metrics::measure(&c.head, &g.strands, &uv, &c.spec.hair);
    assert_eq!(m.roots_off_scalp, 0, "new roots must sit on the scalp (max {} m)", m.max_root_distance_m);
    let before_len = g.strands.lengths();
    apply(&c.head, &mut g, &Edit { op: Op::ScaleLength { factor: 0.5 }, region: Region::All }, &o).unwrap();
    // Trimming never lengthens; resampling a strand with kinks (grown hair pushed off the
    // scalp) cuts a little off the corners, so allow a few per cent short.
    let after_len = g.strands.lengths();
    let ratios: Vec<f32> = before_len.iter().zip(&after_len).map(|(a, b)| b / (0.5 * a)).collect();
    let mean_ratio = ratios.iter().sum::<f32>() / ratios.len() as f32;
    let worst = ratios.iter().copied().fold(f32::INFINITY, f32::min);
    eprintln!("scale 0.5: mean ratio {mean_ratio}, worst {worst}");
    assert!(ratios.iter().all(|&r| r <= 1.001), "a trimmed strand got longer");
    assert!(mean_ratio > 0.97 && worst > 0.8, "mean {mean_ratio} worst {worst}");
    apply(&c.head, &mut g, &Edit { op: Op::ScaleLength { factor: 1.5 }, region: Region::All }, &o).unwrap();
    apply(
        &c.head,
        &mut g,
        &Edit { op: Op::Comb { direction: Vec3::NEG_Z, length_m: 0.05 }, region: Region::Front },
        &o,
    )
    .unwrap();
    assert_eq!(inside(&c.head, &g.strands), 0);
    assert!(g.strands.check_finite().is_ok());
    // Bad arguments are errors naming the operation.
    let e = apply(&c.head, &mut g, &Edit { op: Op::Cut { max_length_m: -1.0 }, region: Region::All }, &o).unwrap_err();
    assert!(e.to_string().contains("--cut"), "{e}");
}

#[test]
fn transfer_fits_child_elderly_woman_and_fat_man() {
    let src = case("a woman with medium length wavy brown hair", 300);
    for prompt in ["a child", "an elderly woman", "a fat man"] {
        let dst_spec = parse_prompt(prompt).unwrap();
        let dst = head_for(&dst_spec);
        let (moved, rep) = transfer(&src.head, &dst, &src.groom, &TransferOptions::default()).unwrap();
        let m = metrics::measure(&dst, &moved.strands, &moved.root_uv, &src.spec.hair);
        assert_eq!(m.points_inside_head, 0, "{prompt}: {rep:?}");
        assert!(m.face_fraction < 0.01, "{prompt}: face {}", m.face_fraction);
        assert!(m.cs_ori >= 0.9, "{prompt}: CS_ori {}", m.cs_ori);
        assert_eq!(m.roots_off_scalp, 0, "{prompt}: max root distance {}", m.max_root_distance_m);
        eprintln!("{prompt}: {rep:?} cs_ori {} face {} c_mean {}", m.cs_ori, m.face_fraction, m.c_mean);
    }
}
