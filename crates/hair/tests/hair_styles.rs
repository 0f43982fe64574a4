//! Every style grown on the real head, measured against the metrics; ordering sweeps;
//! determinism; dense interpolation; bad input.

use glam::Vec3;
use std::sync::OnceLock;
use strandhead_hair::{densify, grow_guides, metrics, GrowOptions, HairError, HairSpec, HeadSurface};
use strandhead_head::{Assets, Head};
use strandhead_spec::hair_words::{Curliness, LengthClass, Parting, Style};

fn head() -> &'static Head {
    static HEAD: OnceLock<Head> = OnceLock::new();
    HEAD.get_or_init(|| {
        let assets = Assets::locate_or_fetch(None).expect("head assets");
        Head::build(&Default::default(), &assets).expect("default head")
    })
}

fn grow(spec: &HairSpec, guides: usize, seed: u64) -> (strandhead_hair::Guides, metrics::HairMetrics) {
    let g = grow_guides(head(), spec, &GrowOptions { guides, points: 100, seed }).unwrap();
    let uv: Vec<_> = g.roots.iter().map(|r| r.uv).collect();
    let m = metrics::measure(head(), &g.strands, &uv, spec);
    (g, m)
}

/// Smallest head SDF any point after a root may have: the pipeline's collision margin
/// (1 mm) plus room for the SDF grid's interpolation.
const MIN_CLEARANCE: f32 = 0.0013;
/// Smallest face-volume SDF without a fringe: the pipeline's face margin (2 mm) plus room.
const MIN_FACE_CLEARANCE: f32 = 0.0023;

#[test]
fn every_style_passes_every_check() {
    let mut failures = Vec::new();
    for style in Style::ALL {
        let spec = HairSpec::for_style(style);
        let (g, m) = grow(&spec, 3000, 7);
        if style == Style::Bald {
            assert_eq!(g.strands.num_strands(), 0);
        } else {
            assert_eq!(g.strands.num_strands(), 3000, "{style:?}");
            assert_eq!(g.strands.uniform_points(), Some(100), "{style:?}");
            g.strands.check_finite().unwrap();
        }
        if !m.checks.all() {
            failures.push(format!("{}: {:?} {m:?}", style.name(), m.checks.failed()));
        }
        if style != Style::Bald {
            // Clear of the pipeline's collision margins from the start (L_colli, L_face = 0,
            // which leave the pinned roots out), so the optimiser has nothing to push.
            let head_min = metrics::clearance(head(), &g.strands).into_iter().fold(f32::INFINITY, f32::min);
            if head_min < MIN_CLEARANCE {
                failures.push(format!("{}: a point {:.2} mm from the head", style.name(), head_min * 1e3));
            }
            let face_min = metrics::face_clearance(head(), &g.strands).into_iter().fold(f32::INFINITY, f32::min);
            if !spec.fringe && face_min < MIN_FACE_CLEARANCE {
                failures.push(format!("{}: a point {:.2} mm from the face volume", style.name(), face_min * 1e3));
            }
            // And not bent by the clearance: C_mean within ±10 % of the class target. The bun's
            // winding bends more than the normal class allows (see docs/HAIR.md).
            let dev = (m.c_mean - spec.c_target).abs() / spec.c_target;
            if style != Style::Bun && dev > 0.1 {
                failures.push(format!(
                    "{}: C_mean {:.4} is {:.0} % off {}",
                    style.name(),
                    m.c_mean,
                    dev * 100.0,
                    spec.c_target
                ));
            }
        }
        // No stray tufts where hair lies over the head: no guide stands out from the head
        // more than 8 mm beyond the median of its neighbours. (The afro's outline is the
        // ellipsoid it is grown to; `afro_is_a_rounded_ball` checks that.)
        if g.params.lies_on_head() && g.params.envelope.is_none() {
            let uv: Vec<_> = g.roots.iter().map(|r| r.uv).collect();
            let pos: Vec<_> = g.roots.iter().map(|r| r.position).collect();
            let pairs = metrics::local_pairs(&pos, &metrics::delaunay_pairs(&uv));
            let stray = metrics::stray_strands(&metrics::standoff(head(), &g.strands), &pairs, 0.008);
            if !stray.is_empty() {
                failures.push(format!("{}: {} stray tufts, e.g. guide {}", style.name(), stray.len(), stray[0]));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn curliness_sweep_orders_c_mean() {
    let mut prev = 0.0;
    for curl in [Curliness::Straight, Curliness::Wavy, Curliness::Curly] {
        let mut spec = HairSpec::for_style(Style::ShoulderLength);
        spec.curliness = curl;
        spec.c_target = curl.c_target();
        let (_, m) = grow(&spec, 600, 3);
        assert!(m.c_mean > prev * 1.3, "{curl:?}: C_mean {} not clearly above {prev}", m.c_mean);
        assert!((m.c_mean - spec.c_target).abs() < 0.3 * spec.c_target, "{curl:?}: {} vs {}", m.c_mean, spec.c_target);
        prev = m.c_mean;
    }
}

#[test]
fn length_sweep_orders_mean_length() {
    let mut prev = f32::INFINITY;
    for style in [Style::LongStraight, Style::ShoulderLength, Style::Bob, Style::Crew, Style::BuzzCut] {
        let spec = HairSpec::for_style(style);
        let (_, m) = grow(&spec, 600, 5);
        assert!(m.mean_length_m < prev, "{style:?}: {} not below {prev}", m.mean_length_m);
        prev = m.mean_length_m;
    }
}

#[test]
fn same_seed_same_hair_other_seed_other_hair() {
    let spec = HairSpec::for_style(Style::LongWavy);
    let (a, _) = grow(&spec, 400, 11);
    let (b, _) = grow(&spec, 400, 11);
    let (c, _) = grow(&spec, 400, 12);
    assert_eq!(a.strands, b.strands);
    assert_ne!(a.strands, c.strands);
    let da = densify(head(), &a, 2000, 1).unwrap();
    let db = densify(head(), &b, 2000, 1).unwrap();
    assert_eq!(da.strands, db.strands);
}

#[test]
fn roots_are_blue_noise_on_the_scalp() {
    let spec = HairSpec::for_style(Style::Crew);
    let (g, m) = grow(&spec, 1000, 2);
    assert_eq!(m.roots_off_scalp, 0);
    let area = head().scalp.area;
    let spacing = (area / 1000.0).sqrt();
    let mut min_d = f32::INFINITY;
    for (i, a) in g.roots.iter().enumerate() {
        for b in &g.roots[i + 1..] {
            min_d = min_d.min(a.position.distance(b.position));
        }
    }
    // White noise would put some pair far closer than this.
    assert!(min_d > 0.35 * spacing, "closest roots {min_d} m, spacing {spacing} m");
}

#[test]
fn mohawk_keeps_the_sides_bald() {
    let (g, _) = grow(&HairSpec::for_style(Style::Mohawk), 800, 1);
    let cx = 0.5 * (head().landmarks.ear_left.x + head().landmarks.ear_right.x);
    assert!(g.roots.iter().all(|r| (r.position.x - cx).abs() < 0.03));
}

#[test]
fn dense_hair_blends_but_not_across_the_parting() {
    let mut spec = HairSpec::for_style(Style::LongStraight);
    spec.parting = Parting::Centre;
    let (g, _) = grow(&spec, 600, 4);
    let d = densify(head(), &g, 10_000, 4).unwrap();
    assert_eq!(d.strands.num_strands(), 10_000);
    assert_eq!(d.strands.uniform_points(), Some(100));
    assert!(d.blended_fraction > 0.5, "blended {}", d.blended_fraction);
    let uv: Vec<_> = d.roots.iter().map(|r| r.uv).collect();
    let m = metrics::measure(head(), &d.strands, &uv, &spec);
    assert_eq!(m.points_inside_head, 0);
    assert_eq!(m.roots_off_scalp, 0);
    assert!(m.face_fraction < 0.01);
    // Near the parting on top, every dense strand heads clearly to one side: averaging the
    // two sides would give strands that go nowhere.
    let cx = 0.5 * (head().landmarks.ear_left.x + head().landmarks.ear_right.x);
    let crown = head().landmarks.crown.y;
    let mut checked = 0;
    for s in d.strands.iter() {
        if (s[0].x - cx).abs() < 0.006 && s[0].y > crown - 0.03 && s[0].z > head().landmarks.ear_left.z {
            checked += 1;
            assert!((s[12].x - s[0].x).abs() > 0.003, "strand at the parting goes nowhere: {:?} → {:?}", s[0], s[12]);
        }
    }
    assert!(checked > 10, "only {checked} strands near the parting");
}

#[test]
fn bad_input_is_refused() {
    let spec = HairSpec::for_style(Style::Bob);
    assert!(matches!(
        grow_guides(head(), &spec, &GrowOptions { guides: 0, points: 100, seed: 0 }),
        Err(HairError::GuideCount(0))
    ));
    assert!(matches!(
        grow_guides(head(), &spec, &GrowOptions { guides: 10, points: 2, seed: 0 }),
        Err(HairError::PointCount(2))
    ));
    let (g, _) = grow(&spec, 50, 0);
    assert!(matches!(densify(head(), &g, 0, 0), Err(HairError::DenseCount(0))));
}

#[test]
fn spec_length_and_curl_reach_the_groom() {
    let spec = strandhead_spec::parse_prompt("A woman with long, curly red hair").unwrap().hair;
    assert_eq!((spec.length, spec.curliness), (LengthClass::Long, Curliness::Curly));
    let (g, m) = grow(&spec, 600, 9);
    assert!(m.checks.length_in_range && m.checks.curvature_on_target, "{m:?}");
    // Hair hangs below the chin.
    let chin = head().landmarks.chin.y;
    let below = g.strands.iter().filter(|s| s.last().unwrap().y < chin).count();
    assert!(below > g.strands.num_strands() / 3);
    // And never sits inside the head.
    assert!(g.strands.points().iter().all(|p| head().head_sdf(*p).0 > -0.0005 || *p == Vec3::ZERO));
}

/// Mean of |tip − root| / arc length: 1 for a straight strand, small for a tightly wound one.
fn extension(strands: &strandhead_geom::StrandSet) -> f32 {
    let lengths = strands.lengths();
    strands.iter().zip(&lengths).map(|(s, l)| s[0].distance(*s.last().unwrap()) / l.max(1e-6)).sum::<f32>()
        / lengths.len() as f32
}

#[test]
fn tight_curls_are_coils_and_curls_are_ringlets_at_the_same_curvature() {
    let (tight, mt) = grow(&HairSpec::for_style(Style::TightCurls), 800, 3);
    let (curly, mc) = grow(&HairSpec::for_style(Style::Curly), 800, 3);
    // Both meet the same C_target (the paper's curly and coily classes share 0.2) ...
    assert!(mt.checks.curvature_on_target && mc.checks.curvature_on_target, "{mt:?} {mc:?}");
    // ... but a coil is a short-pitch spring that shrinks the strand, a curl a looser
    // corkscrew.
    let (et, ec) = (extension(&tight.strands), extension(&curly.strands));
    eprintln!("extension tight {et:.3} curly {ec:.3}");
    assert!(et < 0.8 * ec, "tight curls extension {et:.3} vs curly {ec:.3}");
    // Coils stand out from the scalp; curls gather into ringlets that lie closer.
    let median = |v: &mut Vec<f32>| {
        v.sort_unstable_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let st = median(&mut metrics::standoff(head(), &tight.strands));
    let sc = median(&mut metrics::standoff(head(), &curly.strands));
    eprintln!("standoff tight {st:.4} curly {sc:.4}");
    assert!(st > sc, "tight curls stand {st} m off the head, curls {sc} m");
}

#[test]
fn afro_is_a_rounded_ball() {
    let (g, m) = grow(&HairSpec::for_style(Style::Afro), 1500, 2);
    assert!(m.checks.no_points_in_head && m.checks.curvature_on_target, "{:?}", m.checks.failed());
    // The hair is a ball of even thickness around the head: above the ears every tip is
    // about the same distance out from the head (a length profile would give a wedge).
    let ear_y = head().landmarks.ear_left.y;
    let mut r: Vec<f32> =
        g.strands.iter().map(|s| *s.last().unwrap()).filter(|t| t.y > ear_y).map(|t| head().head_sdf(t).0).collect();
    r.sort_unstable_by(f32::total_cmp);
    let q = |f: f32| r[((r.len() - 1) as f32 * f) as usize];
    let spread = (q(0.9) - q(0.1)) / q(0.5);
    eprintln!("afro tip stand-off p10 {:.3} p50 {:.3} p90 {:.3} spread {spread:.3}", q(0.1), q(0.5), q(0.9));
    assert!(spread < 0.35, "afro outline is not round: tip stand-off spread {spread:.3}");
}
