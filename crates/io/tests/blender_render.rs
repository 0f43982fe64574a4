//! Renders a small output folder with the shipped Blender script
//! (`scripts/blender/render_groom.py`, what `strandhead blender --render` runs) in Cycles
//! and checks that the hair pixels fall in the spec's colour family: dark brown renders
//! dark and brown, platinum renders light.
//!
//! Runs when `python3 -c 'import bpy'` works; `STRANDHEAD_REQUIRE_BLENDER=1` (CI sets it)
//! makes a missing `bpy` a failure instead of a skip.

use glam::Vec3;
use std::path::Path;
use std::process::Command;
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_io::*;

const CENTRE: Vec3 = Vec3::new(0.0, 1.65, 0.0);
const R: f32 = 0.1;

fn have_bpy() -> bool {
    Command::new("python3").args(["-c", "import bpy"]).output().map(|o| o.status.success()).unwrap_or(false)
}

fn sphere() -> TriMesh {
    let (rings, segs) = (32u32, 48u32);
    let mut p = Vec::new();
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = std::f32::consts::TAU * j as f32 / segs as f32;
            p.push(CENTRE + R * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()));
        }
    }
    let mut f = Vec::new();
    for i in 0..rings {
        for j in 0..segs {
            let (a, b) = (i * segs + j, i * segs + (j + 1) % segs);
            f.push([a, a + segs, b]);
            f.push([b, a + segs, b + segs]);
        }
    }
    TriMesh::new(p, f)
}

/// Hair over the top of the sphere, lying on it (roots up to 50° from the crown).
fn cap(n: usize) -> StrandSet {
    let mut s = StrandSet::new();
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    for i in 0..n {
        let th0 = (1.0 - (1.0 - 50f32.to_radians().cos()) * (i as f32 + 0.5) / n as f32).acos();
        let ph = golden * i as f32;
        s.push_strand_iter((0..10).map(|j| {
            let th = th0 + 0.45 * j as f32 / 9.0;
            CENTRE + (R + 0.002) * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
        }));
    }
    s
}

/// Renders the folder and returns the median sRGB colour (by luminance) of the crown band in
/// the centre columns.
fn render_crown(dir: &Path, melanin: f32, redness: f32) -> [f32; 3] {
    let head = sphere();
    let normals: Vec<Vec3> = head.positions.iter().map(|p| (*p - CENTRE).normalize()).collect();
    let skin = vec![[0.85, 0.65, 0.55]; head.positions.len()];
    let mesh = UsdMesh {
        name: "Head",
        mesh: &head,
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &skin, space: ColorSpace::Srgb }),
    };
    let hair = cap(12_000);
    let opts = UsdOptions { default_width: 4e-4, ..Default::default() };
    write_usda_scene(dir.join("hair.usda"), Some(&mesh), Some(&Groom::new(hair)), &opts).unwrap();
    let spec = format!("{{\"hair\":{{\"color\":{{\"melanin\":{melanin},\"melanin_redness\":{redness}}}}}}}");
    std::fs::write(dir.join("spec.json"), spec).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/blender/render_groom.py");
    let png = dir.join("still.png");
    let out = Command::new("python3")
        .arg(&script)
        .arg(dir)
        .args(["--render", png.to_str().unwrap(), "--samples", "12", "--size", "96", "--view", "front"])
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && png.exists(), "render failed:\n{text}");
    let img = image::open(&png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    let px = |x: u32, y: u32| img.get_pixel(x, y).0.map(|c| c as f32 / 255.0);
    let bg = px(1, h - 2);
    let fig = |y: u32| (w / 2 - 4..w / 2 + 4).any(|x| (0..3).map(|k| (px(x, y)[k] - bg[k]).abs()).sum::<f32>() > 0.1);
    let rows: Vec<u32> = (0..h).filter(|&y| fig(y)).collect();
    assert!(rows.len() > (h / 3) as usize, "the head is missing from the render:\n{text}");
    let (top, bottom) = (rows[0], *rows.last().unwrap());
    // Below the silhouette (where the rim light catches the hair) to a fifth of the way down.
    let span = (bottom - top) as f32;
    let (y0, y1) = (top + (0.05 * span) as u32, top + (0.2 * span) as u32);
    let mut band: Vec<[f32; 3]> =
        (y0..=y1).flat_map(|y| (w / 2 - 8..w / 2 + 8).map(move |x| (x, y))).map(|(x, y)| px(x, y)).collect();
    // The median pixel by luminance: specular glints and gaps do not move it.
    band.sort_by(|a, b| lum(*a).total_cmp(&lum(*b)));
    band[band.len() / 2]
}

fn lum(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

#[test]
fn cycles_renders_hair_in_the_spec_colour_family() {
    if !have_bpy() {
        assert!(
            std::env::var("STRANDHEAD_REQUIRE_BLENDER").map(|v| v != "1").unwrap_or(true),
            "STRANDHEAD_REQUIRE_BLENDER=1 but python3 cannot import bpy (pip install bpy==4.2.0)"
        );
        eprintln!("skipped: python3 cannot import bpy");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // STRANDHEAD_KEEP_RENDERS=DIR keeps the two stills there to look at.
    let keep = std::env::var_os("STRANDHEAD_KEEP_RENDERS").map(std::path::PathBuf::from);
    // The colour table's dark brown and platinum blonde (melanin, redness).
    let crown = |name: &str, melanin: f32, redness: f32| {
        let c = render_crown(dir.path(), melanin, redness);
        if let Some(k) = &keep {
            std::fs::create_dir_all(k).unwrap();
            std::fs::copy(dir.path().join("still.png"), k.join(format!("{name}.png"))).unwrap();
        }
        c
    };
    let dark = crown("dark_brown", 0.78, 0.25);
    let platinum = crown("platinum", 0.06, 0.1);
    eprintln!(
        "crown colour: dark brown {dark:?} (lum {:.2}), platinum {platinum:?} (lum {:.2})",
        lum(dark),
        lum(platinum)
    );
    assert!(lum(dark) < 0.25 && dark[0] > dark[2], "dark brown hair is not dark brown: {dark:?}");
    assert!(lum(platinum) > 0.45, "platinum hair is not light: {platinum:?}");
    assert!(lum(platinum) > 2.0 * lum(dark));
}
