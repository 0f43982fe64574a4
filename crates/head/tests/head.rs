//! Head tests on the real MakeHuman assets (fetched into the cache on first use).
//! Heads are built once per prompt and shared; most use coarse SDF grids (the grid
//! accuracy test builds the full 128-node grid once).

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, OnceLock};
use strandhead_head::{Assets, BuildOptions, Head, Region};

fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| Assets::locate_or_fetch(None).expect("head assets (see docs/HEAD.md for the manual step)"))
}

/// A head per prompt with 24-node SDF grids, built once.
fn head(prompt: &str) -> Arc<Head> {
    static CACHE: OnceLock<Mutex<BTreeMap<String, Arc<Head>>>> = OnceLock::new();
    let map = CACHE.get_or_init(|| Mutex::new(BTreeMap::new()));
    if let Some(h) = map.lock().unwrap().get(prompt) {
        return h.clone();
    }
    let spec = strandhead_spec::parse_prompt(prompt).unwrap().head;
    let h = Arc::new(Head::build_with(&spec, assets(), &BuildOptions::with_sdf_resolution(24)).unwrap());
    map.lock().unwrap().insert(prompt.to_string(), h.clone());
    h
}

/// The default head with the full-resolution SDF grids.
fn full_head() -> &'static Head {
    static H: OnceLock<Head> = OnceLock::new();
    H.get_or_init(|| Head::build(&strandhead_spec::parse_prompt("a man").unwrap().head, assets()).unwrap())
}

fn extent(h: &Head, region: Region) -> (Vec3, Vec3) {
    let pts: Vec<Vec3> =
        (0..h.mesh.positions.len()).filter(|&v| h.regions[v] == region).map(|v| h.mesh.positions[v]).collect();
    let lo = pts.iter().fold(Vec3::splat(f32::INFINITY), |a, p| a.min(*p));
    let hi = pts.iter().fold(Vec3::splat(f32::NEG_INFINITY), |a, p| a.max(*p));
    (lo, hi)
}

/// Width of the face at the mouth's height (the lower face).
fn lower_face_width(h: &Head) -> f32 {
    let l = &h.landmarks;
    let eye_y = 0.5 * (l.eye_left.y + l.eye_right.y);
    let y = l.chin.y + 0.35 * (eye_y - l.chin.y);
    let zmin = l.axis_z + 0.5 * (l.eye_left.z - l.axis_z);
    let band: Vec<&Vec3> = h.mesh.positions.iter().filter(|p| (p.y - y).abs() < 0.006 && p.z > zmin).collect();
    band.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max) - band.iter().map(|p| p.x).fold(f32::INFINITY, f32::min)
}

#[test]
fn adult_head_is_closed_sized_and_deterministic() {
    let h = head("a man");
    assert!(h.mesh.is_closed_consistent());
    assert!(h.mesh.signed_volume() > 0.0);
    let hh = h.landmarks.head_height();
    assert!((0.20..=0.30).contains(&hh), "crown to chin {hh} m");
    assert!((0.02..=0.06).contains(&h.scalp.area), "scalp area {} m²", h.scalp.area);
    let (lo, hi) = h.bounds();
    assert!(lo.y > 1.3 && hi.y < 1.95, "head sits on a standing body: {lo} {hi}");
    assert_eq!(h.eyes.len(), 2);
    assert!(h.landmarks.eye_left.x > 0.0 && h.landmarks.eye_right.x < 0.0, "left eye on +x");
    let again = Head::build_with(&h.spec, assets(), &BuildOptions::with_sdf_resolution(24)).unwrap();
    assert_eq!(again.mesh, h.mesh, "same spec, same mesh");
    assert_eq!(again.scalp.uv, h.scalp.uv);
}

#[test]
fn scalp_stops_at_a_natural_hairline() {
    let h = head("a man");
    let l = &h.landmarks;
    let eye_y = 0.5 * (l.eye_left.y + l.eye_right.y);
    // In front of the ears the scalp stays well above the eyes (the nape may go lower).
    for p in h.scalp.mesh.positions.iter().filter(|p| l.azimuth_deg(**p) < l.ear_front_deg - 10.0) {
        assert!(p.y > eye_y + 0.03, "scalp reaches down the forehead or face: {p}");
    }
    // Not on the ears, and covers the crown and the back of the head.
    assert!(h.scalp.head_vertex.iter().all(|&v| h.regions[v as usize] == Region::Scalp));
    let top = h.scalp.project(l.crown + Vec3::Y * 0.05);
    assert!(top.position.distance(l.crown) < 0.03);
    let back = h.scalp.project(Vec3::new(0.0, eye_y, l.axis_z - 0.3));
    assert!(back.normal.z < -0.5, "scalp covers the back of the head");
    // The face region is in front and below the hairline.
    let (flo, fhi) = extent(&h, Region::Face);
    assert!(flo.y < l.chin.y + 0.02 && fhi.y < h.scalp.mesh.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max));
}

#[test]
fn scalp_chart_is_bijective_with_low_distortion() {
    let h = head("a woman");
    let s = &h.scalp;
    let areas = s.uv_signed_areas();
    assert!(
        areas.iter().all(|&a| a < 0.0),
        "{} flipped or degenerate uv triangles",
        areas.iter().filter(|&&a| a >= 0.0).count()
    );
    assert!(s.uv.iter().all(|q| (*q - Vec2::splat(0.5)).length() <= 0.5 + 1e-5));
    let mut conf: Vec<f32> = s.distortion().iter().map(|d| d.0).collect();
    conf.sort_by(f32::total_cmp);
    let median = conf[conf.len() / 2];
    let p95 = conf[conf.len() * 95 / 100];
    eprintln!("scalp chart conformal distortion: median {median:.3}, 95th percentile {p95:.3}");
    assert!(median < 2.0 && p95 < 3.5, "median {median} p95 {p95}");
    // Orientation: +u toward the left ear (+x), +v toward the forehead (+z).
    let left = s.locate(Vec2::new(0.9, 0.5)).unwrap();
    let right = s.locate(Vec2::new(0.1, 0.5)).unwrap();
    assert!(left.position.x > 0.03 && right.position.x < -0.03);
    let front = s.locate(Vec2::new(0.5, 0.9)).unwrap();
    let back = s.locate(Vec2::new(0.5, 0.1)).unwrap();
    assert!(front.position.z > back.position.z + 0.05);
    assert!(s.locate(Vec2::new(0.02, 0.02)).is_none(), "outside the disc chart");
    // Frames are orthonormal and T follows +u.
    for q in [Vec2::new(0.5, 0.5), Vec2::new(0.3, 0.7), Vec2::new(0.7, 0.2)] {
        let p = s.locate(q).unwrap();
        assert!((p.uv - q).length() < 1e-4);
        assert!(p.normal.dot(p.tangent).abs() < 1e-4 && (p.bitangent - p.normal.cross(p.tangent)).length() < 1e-5);
        let ahead = s.locate(q + Vec2::new(0.02, 0.0)).unwrap();
        assert!((ahead.position - p.position).normalize().dot(p.tangent) > 0.8);
        // Round trip through project.
        let back = s.project(p.position + p.normal * 0.002);
        assert!((back.uv - q).length() < 0.01, "{q} → {}", back.uv);
    }
}

/// Grid-vs-exact errors (m) on `n` points offset by `offsets` along random face normals
/// (fixed seed): mean, 99th percentile, max.
fn grid_errors(
    mesh: &strandhead_geom::TriMesh,
    grid: &strandhead_head::SdfGrid,
    offsets: (f32, f32),
    n: usize,
) -> (f32, f32, f32) {
    let exact = strandhead_head::MeshSdf::new(mesh);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut errs = Vec::new();
    for _ in 0..n {
        let f = mesh.faces[rng.gen_range(0..mesh.faces.len())];
        let [a, b, c] = f.map(|v| mesh.positions[v as usize]);
        let (u, v): (f32, f32) = (rng.gen(), rng.gen());
        let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        let p = a + (b - a) * u + (c - a) * v + nrm * rng.gen_range(offsets.0..offsets.1);
        errs.push((grid.value(p) - exact.distance(p)).abs());
    }
    errs.sort_by(f32::total_cmp);
    let mean = errs.iter().sum::<f32>() / errs.len() as f32;
    (mean, errs[errs.len() * 99 / 100], errs[errs.len() - 1])
}

#[test]
fn grid_sdf_matches_exact_within_a_millimetre_near_the_surface() {
    let h = full_head();
    assert!(h.sdf.dims.iter().max().unwrap() >= &128, "{:?}", h.sdf.dims);
    assert!(!h.sdf.bricks.is_empty(), "the head grid refines its crease cells");
    for (name, mesh, grid) in [("head", &h.mesh, &h.sdf), ("face volume", &h.face_volume, &h.face_sdf)] {
        for offsets in [(0.0, 0.02), (-0.02, 0.02)] {
            let (mean, p99, max) = grid_errors(mesh, grid, offsets, 6000);
            eprintln!(
                "{name} grid SDF vs exact, offsets {offsets:?} m: mean {:.3} mm, p99 {:.3} mm, max {:.3} mm",
                1e3 * mean,
                1e3 * p99,
                1e3 * max
            );
            // Bricks in the crease cells (ear folds, lips, the medial axis) keep the worst
            // case under a millimetre (docs/HEAD.md has the 20 000-point table).
            assert!(mean < 1.5e-4 && p99 < 6e-4 && max < 1e-3, "{name} {offsets:?}: mean {mean} p99 {p99} max {max}");
        }
    }
    // The gradient is the derivative of the value, in bricks too (central differences on
    // points outside the surface, skipping the few where a difference straddles a cell
    // face, where the piecewise-trilinear field has a kink).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut checked, mut agree) = (0, 0);
    for _ in 0..400 {
        let v = rng.gen_range(0..h.mesh.positions.len());
        let p = h.mesh.positions[v] + h.normals[v] * rng.gen_range(0.001..0.02);
        let (_, g) = h.sdf.value_grad(p);
        let e = 1e-5;
        let fd = Vec3::new(
            h.sdf.value(p + Vec3::X * e) - h.sdf.value(p - Vec3::X * e),
            h.sdf.value(p + Vec3::Y * e) - h.sdf.value(p - Vec3::Y * e),
            h.sdf.value(p + Vec3::Z * e) - h.sdf.value(p - Vec3::Z * e),
        ) / (2.0 * e);
        checked += 1;
        agree += ((fd - g).length() < 0.02) as usize;
    }
    assert!(agree * 100 >= checked * 97, "gradient matches differences at {agree} of {checked} points");
    let other = Head::build(&strandhead_spec::parse_prompt("an elderly fat man").unwrap().head, assets()).unwrap();
    let (mean, p99, max) = grid_errors(&other.mesh, &other.sdf, (0.0, 0.02), 6000);
    eprintln!("elderly fat man, 0..2 cm: mean {:.3} mm, p99 {:.3} mm, max {:.3} mm", 1e3 * mean, 1e3 * p99, 1e3 * max);
    assert!(max < 1e-3 && p99 < 6e-4, "elderly fat man: p99 {p99} max {max}");
    // Inside / outside and the gradient points outward.
    let c = h.center();
    assert!(
        h.sdf.value(c) < -0.01 && h.exact_sdf.distance(c) < -0.01,
        "{} {}",
        h.sdf.value(c),
        h.exact_sdf.distance(c)
    );
    let top = h.landmarks.crown + Vec3::Y * 0.01;
    let (d, g) = h.sdf.value_grad(top);
    assert!((d - 0.01).abs() < 2e-3 && g.y > 0.9, "{d} {g}");
    // The face volume: in front of the nose is inside, behind the head is outside.
    let nose_tip = h.mesh.positions.iter().copied().max_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
    assert!(h.face_sdf.value(nose_tip + Vec3::Z * 0.02) < 0.0);
    assert!(h.face_sdf.value(Vec3::new(0.0, h.landmarks.crown.y - 0.05, h.landmarks.axis_z - 0.1)) > 0.05);
    assert!(h.face_volume.is_closed_consistent());
}

#[test]
fn prompts_move_the_geometry_the_stated_way() {
    let big = head("a man with big ears");
    let small = head("a man with small ears");
    let ear = |h: &Head| {
        let (lo, hi) = extent(h, Region::Ear);
        let _ = (lo, hi);
        // Height of the left ear's vertices.
        let ys: Vec<f32> = (0..h.mesh.positions.len())
            .filter(|&v| h.regions[v] == Region::Ear && h.mesh.positions[v].x > 0.0)
            .map(|v| h.mesh.positions[v].y)
            .collect();
        ys.iter().fold(f32::MIN, |a, &b| a.max(b)) - ys.iter().fold(f32::MAX, |a, &b| a.min(b))
    };
    assert!(ear(&big) > ear(&small) * 1.1, "big ears {} vs small {}", ear(&big), ear(&small));
    let fat = head("a fat man");
    let thin = head("a thin man");
    assert!(
        lower_face_width(&fat) > lower_face_width(&thin) + 0.003,
        "{} vs {}",
        lower_face_width(&fat),
        lower_face_width(&thin)
    );
    let child = head("a child");
    let adult = head("an adult");
    assert!(child.landmarks.head_height() < adult.landmarks.head_height());
    assert!(child.mesh.area() < adult.mesh.area());
    let old = head("an elderly man");
    let young = head("a young man");
    let moved = old.mesh.positions.iter().zip(&young.mesh.positions).map(|(a, b)| a.distance(*b)).fold(0f32, f32::max);
    assert!(moved > 0.003, "elderly and young differ by at most {moved} m");
}

#[test]
fn the_papers_prompts_all_parse_and_build() {
    let text = include_str!("paper_prompts.txt");
    let prompts: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(prompts.len(), 30);
    for p in prompts {
        let h = head(p);
        assert!(h.mesh.is_closed_consistent(), "{p}");
        let hh = h.landmarks.head_height();
        assert!((0.15..=0.30).contains(&hh), "{p}: crown to chin {hh}");
        assert!(h.scalp.area > 0.015 && h.scalp.area < 0.07, "{p}: scalp {}", h.scalp.area);
    }
}

#[test]
fn bad_specs_are_errors_naming_the_field() {
    let mut spec = strandhead_spec::head_words::HeadSpec::default();
    spec.targets.insert("ears/ear-size".into(), 0.5);
    let e = Head::build(&spec, assets()).unwrap_err().to_string();
    assert!(e.contains("ears/ear-size"), "{e}");
    let spec = strandhead_spec::head_words::HeadSpec { age_years: 300.0, ..Default::default() };
    assert!(Head::build(&spec, assets()).unwrap_err().to_string().contains("age_years"));
}

#[test]
fn every_word_rule_modifier_exists_in_makehuman() {
    let cat = strandhead_head::mhdata::modifier_catalog(&assets().path("targets/target.json")).unwrap();
    for k in strandhead_spec::head_words::all_modifier_keys() {
        assert!(cat.contains_key(k), "word rules use unknown modifier {k}");
    }
}

#[test]
fn flame_models_are_placed_at_the_default_heads_eyes() {
    let h = Head::build_with(&Default::default(), assets(), &BuildOptions::with_sdf_resolution(8)).unwrap();
    let mid = 0.5 * (h.landmarks.eye_left + h.landmarks.eye_right);
    eprintln!("default head eye midpoint {mid}");
    assert!(mid.distance(strandhead_head::flame::EYE_MIDPOINT) < 0.003, "{mid}");
}
