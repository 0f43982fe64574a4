//! The face parts of the head on the real MakeHuman assets: eyes seated in the sockets
//! with a round iris of the prompt's colour, one planar neck cut, the skin texture.

use glam::{Vec2, Vec3};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, OnceLock};
use strandhead_head::{Assets, BuildOptions, Head};

fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| Assets::locate_or_fetch(None).expect("head assets (see docs/HEAD.md for the manual step)"))
}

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

const PROMPTS: [&str; 4] = ["a man with blue eyes", "a little girl", "an elderly African woman", "a fat asian man"];

#[test]
fn eyes_sit_in_the_sockets_with_the_lids_around_them() {
    for p in PROMPTS {
        let h = head(p);
        assert_eq!(h.eyes.len(), 2);
        for (k, e) in h.eyes.iter().enumerate() {
            assert!(e.is_closed_consistent(), "{p}: eye {k}");
            assert_eq!(h.eye_albedo[k].len(), e.positions.len());
            let c = h.eye_centers()[k];
            // The cornea shows through the lids, close to the skin (not floating in front).
            let front = *e.positions.iter().max_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
            let d = h.exact_sdf.distance(front);
            assert!(d > 0.0 && d < 0.005, "{p}: cornea {d} m in front of the skin");
            // Most of the iris is visible; the lids cover the sclera's sides.
            let iris: Vec<Vec3> = e
                .positions
                .iter()
                .zip(&h.eye_albedo[k])
                .filter(|(q, col)| q.z > c.z && col.iter().any(|&x| x < 0.6) && col.iter().any(|&x| x > 0.05))
                .map(|(q, _)| *q)
                .collect();
            let shown = iris.iter().filter(|q| h.exact_sdf.distance(**q) > 0.0).count() as f32 / iris.len() as f32;
            assert!(shown > 0.5, "{p}: only {:.0} % of the iris shows", 100.0 * shown);
            // Seated: the back of the eyeball lies against the socket, within 6 mm of the skin.
            let back = *e.positions.iter().min_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
            assert!(h.exact_sdf.distance(back).abs() < 0.006, "{p}: eyeball back {back} far from the socket");
        }
    }
    assert_eq!(head("a man with blue eyes").eye_color, "blue");
    assert_ne!(head("an elderly African woman").eye_color, "blue");
}

#[test]
fn the_neck_is_cut_by_one_plane_and_capped_flat() {
    for p in PROMPTS {
        let h = head(p);
        assert!(h.mesh.is_closed_consistent() && h.mesh.signed_volume() > 0.0, "{p}");
        let cap = &h.mesh.faces[h.neck_cap_start..];
        let ys: Vec<f32> = cap.iter().flatten().map(|&v| h.mesh.positions[v as usize].y).collect();
        let (lo, hi) = ys.iter().fold((f32::MAX, f32::MIN), |(l, u), &y| (l.min(y), u.max(y)));
        assert!(hi - lo < 1e-5, "{p}: the cap is not planar ({lo}..{hi})");
        let bottom = h.bounds().0.y;
        assert!((bottom - lo).abs() < 1e-5, "{p}: nothing below the cut");
        for f in cap {
            let [a, b, c] = f.map(|v| h.mesh.positions[v as usize]);
            assert!((b - a).cross(c - a).y < 0.0, "{p}: cap triangle faces up");
        }
        // A plausible height: below the chin, above the trapezius (MakeHuman's neck is short:
        // 2.5 cm from the menton to the cut on the default man).
        let l = &h.landmarks;
        let below = l.chin.y - lo;
        let hh = l.head_height();
        assert!(below > 0.08 * hh && below < 0.45 * hh, "{p}: cut {below} m below the chin (head {hh} m)");
        // The opening is a neck: its perimeter is that of a neck of this head size.
        let rim: Vec<Vec3> = cap.iter().flat_map(|f| [f[0], f[1]]).map(|v| h.mesh.positions[v as usize]).collect();
        let (rlo, rhi) = rim.iter().fold((Vec3::MAX, Vec3::MIN), |(l, u), q| (l.min(*q), u.max(*q)));
        let width = rhi.x - rlo.x;
        assert!(width > 0.3 * hh && width < 0.75 * hh, "{p}: neck {width} m wide (head {hh} m)");
    }
}

#[test]
fn skin_texture_has_redder_darker_lips_and_follows_the_tone() {
    let h = head("a man with blue eyes");
    let t = h.skin_texture(assets(), 256).unwrap();
    assert_eq!((t.width, t.height, t.rgb.len()), (256, 256, 256 * 256 * 3));
    let again = h.skin_texture(assets(), 256).unwrap();
    assert_eq!(t, again, "same head, same texture");
    let uv = h.uv.as_ref().expect("MakeHuman heads have UVs");
    assert_eq!(uv.faces.len(), h.mesh.faces.len());
    assert!(uv.uvs.iter().all(|q| (0.0..=1.0).contains(&q.x) && (0.0..=1.0).contains(&q.y)));
    // Lip vertices (by MPFB's lip mask) against the rest of the face, in the texture.
    let mask = image::open(assets().path("textures/mpfb_lips.jpg")).unwrap().into_luma8();
    let mask_at = |q: Vec2| {
        let x = ((q.x * mask.width() as f32) as u32).min(mask.width() - 1);
        let y = (((1.0 - q.y) * mask.height() as f32) as u32).min(mask.height() - 1);
        mask.get_pixel(x, y)[0] as f32 / 255.0
    };
    let (mut lips, mut skin) = (Vec::new(), Vec::new());
    for f in 0..h.neck_cap_start {
        for c in 0..3 {
            let i = uv.faces[f][c] as usize;
            let col = t.sample(uv.uvs[i]);
            let m = mask_at(uv.uvs[i]);
            if m > 0.7 {
                lips.push(col);
            } else if m < 0.05 && h.regions[h.mesh.faces[f][c] as usize] == strandhead_head::Region::Face {
                skin.push(col);
            }
        }
    }
    assert!(lips.len() > 20 && skin.len() > 200, "{} lip and {} skin corners", lips.len(), skin.len());
    let mean =
        |v: &[[f32; 3]]| -> [f32; 3] { std::array::from_fn(|k| v.iter().map(|c| c[k]).sum::<f32>() / v.len() as f32) };
    let (ml, ms) = (mean(&lips), mean(&skin));
    assert!(ml[1] / ml[0] < ms[1] / ms[0] - 0.05, "lips {ml:?} not redder than skin {ms:?}");
    assert!(ml[0] + ml[1] + ml[2] < ms[0] + ms[1] + ms[2], "lips {ml:?} not darker than skin {ms:?}");
    // The skin tone follows the spec: a darker skin gives a darker texture.
    let dark = head("an elderly African woman").skin_texture(assets(), 64).unwrap();
    let light = h.skin_texture(assets(), 64).unwrap();
    let avg = |t: &strandhead_head::SkinTexture| t.rgb.iter().map(|&b| b as f64).sum::<f64>() / t.rgb.len() as f64;
    assert!(avg(&dark) < 0.7 * avg(&light), "{} vs {}", avg(&dark), avg(&light));
    assert!(h.skin_texture(assets(), 3).is_err(), "size out of range");
}
