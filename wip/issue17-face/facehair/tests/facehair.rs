//! Face hair on real heads: brows over the eyes lying flat, lashes on the lid margins,
//! facial hair in its zones with the lengths of its class, nothing inside the head.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, OnceLock};
use strandhead_facehair::beard::{BeardZones, Zone};
use strandhead_facehair::{grow, HairGroup};
use strandhead_head::{Assets, BuildOptions, Head};
use strandhead_spec::Spec;

fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| Assets::locate_or_fetch(None).expect("head assets (see docs/HEAD.md for the manual step)"))
}

/// One head per head spec (prompts that differ only in hair words share it).
fn head(spec: &Spec) -> Arc<Head> {
    static CACHE: OnceLock<Mutex<BTreeMap<String, Arc<Head>>>> = OnceLock::new();
    let mut key_spec = spec.head.clone();
    key_spec.face = Default::default();
    key_spec.facial_hair = None;
    let key = serde_json::to_string(&key_spec).unwrap();
    let map = CACHE.get_or_init(|| Mutex::new(BTreeMap::new()));
    if let Some(h) = map.lock().unwrap().get(&key) {
        return h.clone();
    }
    let h = Arc::new(Head::build_with(&spec.head, assets(), &BuildOptions::with_sdf_resolution(24)).unwrap());
    map.lock().unwrap().insert(key, h.clone());
    h
}

fn groups(prompt: &str) -> (Arc<Head>, Vec<HairGroup>) {
    let spec = strandhead_spec::parse_prompt(prompt).unwrap();
    let h = head(&spec);
    let g = grow(&h, &spec.head.face, &spec.hair.color, 7);
    (h, g)
}

fn group<'a>(g: &'a [HairGroup], name: &str) -> &'a HairGroup {
    g.iter()
        .find(|x| x.name == name)
        .unwrap_or_else(|| panic!("no {name} group in {:?}", g.iter().map(|x| &x.name).collect::<Vec<_>>()))
}

fn no_point_inside(h: &Head, g: &HairGroup) {
    let inside = g.strands.points().iter().filter(|p| h.exact_sdf.distance(**p) < 0.0).count();
    assert_eq!(inside, 0, "{}: {inside} of {} points inside the head", g.name, g.strands.num_points());
}

#[test]
fn brows_lie_over_the_eyes_and_point_outward() {
    let (h, g) = groups("a man");
    let b = group(&g, "eyebrows");
    assert!(b.follows_head);
    assert!((500..=800).contains(&b.strands.num_strands()), "{} brow hairs", b.strands.num_strands());
    no_point_inside(&h, b);
    let l = h.landmarks;
    let mut outward = 0;
    for s in b.strands.iter() {
        let (root, tip) = (s[0], s[s.len() - 1]);
        let eye = if root.x > 0.0 { l.eye_left } else { l.eye_right };
        assert!(root.y > eye.y + 0.008 && root.y < eye.y + 0.04, "root {root} not over the eye {eye}");
        assert!(root.z > eye.z - 0.01, "root {root} not on the front of the face");
        // Nearly flat: the tip stays within 3 mm of the skin.
        assert!(h.exact_sdf.distance(tip) < 0.004, "brow hair sticks out: tip {tip}");
        if (tip.x - root.x) * root.x.signum() > 0.0 {
            outward += 1;
        }
    }
    assert!(outward as f32 > 0.6 * b.strands.num_strands() as f32, "{outward} point outward");
    let (_, bushy) = groups("a man with bushy eyebrows");
    let bb = group(&bushy, "eyebrows");
    assert!(bb.strands.num_strands() as f32 > 1.4 * b.strands.num_strands() as f32);
    let len = |g: &HairGroup| g.strands.lengths().iter().sum::<f32>() / g.strands.num_strands() as f32;
    assert!(len(bb) > 1.2 * len(b), "bushy brows are longer");
    // Bushy eyebrows change the brows only.
    assert_eq!(g.len(), bushy.len());
    assert_eq!(group(&g, "eyelashes"), group(&bushy, "eyelashes"));
}

#[test]
fn lashes_line_the_lids_and_curl_away_from_the_eye() {
    let (h, g) = groups("a woman");
    let lashes = group(&g, "eyelashes");
    no_point_inside(&h, lashes);
    let n = lashes.strands.num_strands();
    assert!((2 * 150..=2 * 200).contains(&n), "{n} lashes");
    let l = h.landmarks;
    let (mut upper, mut lower) = (0, 0);
    for s in lashes.strands.iter() {
        let root = s[0];
        let eye = if root.x > 0.0 { l.eye_left } else { l.eye_right };
        assert!(root.distance(eye) < 0.02, "lash root {root} far from the eye {eye}");
        let tip = s[s.len() - 1];
        assert!(tip.z > root.z, "lash points back into the eye");
        if root.y > eye.y {
            upper += 1;
            assert!(tip.y > root.y, "upper lash not curling up");
        } else {
            lower += 1;
            assert!(tip.y < root.y + 0.001, "lower lash not curling down");
        }
    }
    assert!(upper > 2 * 100 && upper > 2 * lower && lower > 0, "upper {upper} lower {lower}");
}

#[test]
fn facial_hair_grows_in_its_zone_with_its_class_length() {
    for (prompt, lo, hi) in [
        ("a man with stubble", 0.001, 0.003),
        ("a man with a short beard", 0.005, 0.02),
        ("a man with a full beard", 0.02, 0.06),
        ("a man with a long beard", 0.08, 0.2),
    ] {
        let (h, g) = groups(prompt);
        let beard = group(&g, "beard");
        assert!(!beard.follows_head);
        assert!(beard.strands.num_strands() > 500, "{prompt}: {} hairs", beard.strands.num_strands());
        no_point_inside(&h, beard);
        let map = BeardZones::new(&h);
        for (i, s) in beard.strands.iter().enumerate() {
            assert!(map.zone_at(&h, s[0]).is_some(), "{prompt}: root {i} at {} outside the beard zones", s[0]);
        }
        let lengths = beard.strands.lengths();
        let out = lengths.iter().filter(|&&x| x < lo * 0.98 || x > hi * 1.02).count();
        assert_eq!(out, 0, "{prompt}: {out} hairs outside {lo}..{hi} m");
    }
}

#[test]
fn moustache_words_change_the_moustache() {
    let (h, plain) = groups("a man with a mustache");
    let (_, thick) = groups("a man with a thick mustache");
    let (m, t) = (group(&plain, "moustache"), group(&thick, "moustache"));
    assert!(t.strands.num_strands() as f32 > 1.3 * m.strands.num_strands() as f32);
    no_point_inside(&h, m);
    let map = BeardZones::new(&h);
    assert!(m.strands.iter().all(|s| map.zone_at(&h, s[0]) == Some(Zone::UpperLip)));
    assert!(plain.iter().all(|g| g.name != "beard"), "a moustache alone grows no beard");
    // Facial hair colour words colour the facial hair only.
    let (_, grey) = groups("a man with a gray beard and black hair");
    let b = group(&grey, "beard");
    let mean: Vec<f32> =
        (0..3).map(|k| b.color_srgb.iter().map(|c| c[k]).sum::<f32>() / b.color_srgb.len() as f32).collect();
    assert!(mean[0] > 0.35 && (mean[0] - mean[2]).abs() < 0.08, "gray beard {mean:?}");
    let brows = group(&grey, "eyebrows");
    assert!(
        brows.color_srgb.iter().map(|c| c[0]).sum::<f32>() / (brows.color_srgb.len() as f32) < 0.2,
        "brows follow the black hair"
    );
    // Same inputs, same strands.
    let (_, again) = groups("a man with a gray beard and black hair");
    assert_eq!(grey, again);
}
