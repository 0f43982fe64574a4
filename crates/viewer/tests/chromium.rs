//! Opens viewer.html in headless Chromium (Debian's package, SwiftShader WebGL, no network)
//! and checks the front view: hair pixels on top of the head, skin pixels in the middle of
//! the face, the page's counts in the DOM.
//!
//! Runs when `chromium` is on PATH and three.js can be had (cache or `npm pack`); otherwise
//! prints that it was skipped. `STRANDHEAD_REQUIRE_CHROMIUM=1` (CI sets it) makes either
//! missing a failure.

use glam::Vec3;
use std::path::Path;
use std::process::Command;
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_viewer::*;

const SKIN: [f32; 3] = [0.87, 0.66, 0.54];
const HAIR: [f32; 3] = [0.22, 0.12, 0.06];
const CENTRE: Vec3 = Vec3::new(0.0, 1.65, 0.0);
const R: f32 = 0.1;

fn required() -> bool {
    std::env::var("STRANDHEAD_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1")
}

fn sphere(rings: u32, segs: u32) -> TriMesh {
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

/// A cap of hair over the top of the sphere (roots up to 45° from the crown, running 17°
/// down the surface), so the front view has hair above and skin below.
fn cap(n: usize) -> StrandSet {
    let mut s = StrandSet::new();
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    for i in 0..n {
        let th0 = (1.0 - (1.0 - 45f32.to_radians().cos()) * (i as f32 + 0.5) / n as f32).acos();
        let ph = golden * i as f32;
        s.push_strand_iter((0..12).map(|j| {
            let th = th0 + 0.3 * j as f32 / 11.0;
            CENTRE + (R + 0.003) * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
        }));
    }
    s
}

#[test]
fn front_view_shows_hair_on_top_and_skin_in_the_face() {
    if Command::new("chromium").arg("--version").output().is_err() {
        assert!(!required(), "STRANDHEAD_REQUIRE_CHROMIUM=1 but chromium is not installed (apt-get install chromium)");
        eprintln!("skipped: chromium is not installed");
        return;
    }
    let three = match ThreeJs::locate_or_fetch() {
        Ok(t) => t,
        Err(e) => {
            assert!(!required(), "STRANDHEAD_REQUIRE_CHROMIUM=1 but three.js is unavailable: {e}");
            eprintln!("skipped: {e}");
            return;
        }
    };
    let head = sphere(48, 64);
    let hair = cap(6000);
    let n = hair.num_strands();
    let (root, tip) = (vec![HAIR; n], vec![HAIR; n]);
    let meshes = [ViewerMesh { name: "Head", mesh: &head, colors_srgb: None, base_srgb: SKIN }];
    let groups = [ViewerGroup { name: "scalp", strands: &hair, root_srgb: &root, tip_srgb: &tip }];
    let opts = ViewerOptions { title: "test <head>".into(), ..Default::default() };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("viewer.html");
    write_viewer(&page, &meshes, &groups, &three, &opts).unwrap();
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("<script src") && !html.contains("<link"), "the page must load nothing");
    assert!(html.contains("test &lt;head&gt;"));

    let shot = dir.path().join("front.png");
    let run = |extra: &[&str], hash: &str| {
        Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--hide-scrollbars",
                "--window-size=400,400",
                "--virtual-time-budget=15000",
            ])
            .arg(format!("--user-data-dir={}", dir.path().join("profile").display()))
            .args(extra)
            .arg(format!("file://{}{hash}", page.display()))
            .output()
            .unwrap()
    };
    let dom = run(&["--dump-dom"], "");
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(dom.contains("data-ready=\"1\""), "the page's script did not finish:\n{}", &dom[..dom.len().min(2000)]);
    assert!(dom.contains("6,000 strands"), "counts missing from the page");
    // Without the panel, which would cover the centre column's top.
    let out = run(&[&format!("--screenshot={}", shot.display())], "#clean");
    if let Ok(k) = std::env::var("STRANDHEAD_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, k).unwrap();
    }
    assert!(shot.exists(), "no screenshot: {}", String::from_utf8_lossy(&out.stderr));
    check_front_view(&shot);
}

/// Along the centre column: the top of the figure is hair-coloured, its middle skin-coloured.
fn check_front_view(png: &Path) {
    let img = image::open(png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    let px = |x: u32, y: u32| img.get_pixel(x, y).0.map(|c| c as f32 / 255.0);
    let bg = px(2, h - 2);
    let differs = |c: [f32; 3]| (0..3).map(|k| (c[k] - bg[k]).abs()).sum::<f32>() > 0.15;
    let x = w / 2;
    let rows: Vec<u32> = (0..h).filter(|&y| differs(px(x, y))).collect();
    assert!(rows.len() > (h / 4) as usize, "the head covers only {} rows of the centre column", rows.len());
    let (top, bottom) = (rows[0], *rows.last().unwrap());
    let span = (bottom - top) as f32;
    let band = |a: f32, b: f32| -> Vec<[f32; 3]> {
        ((top as f32 + a * span) as u32..(top as f32 + b * span) as u32).map(|y| px(x, y)).collect()
    };
    let is_hair = |c: &[f32; 3]| c[0] + c[1] + c[2] < 1.2 && c[0] >= c[2];
    let is_skin = |c: &[f32; 3]| c[0] > 0.45 && c[0] > c[1] && c[1] > c[2] && c[0] + c[1] + c[2] > 1.2;
    let frac =
        |v: &[[f32; 3]], f: &dyn Fn(&[f32; 3]) -> bool| v.iter().filter(|c| f(c)).count() as f32 / v.len() as f32;
    let crown = band(0.0, 0.12);
    let face = band(0.45, 0.75);
    let (hair_top, skin_face) = (frac(&crown, &is_hair), frac(&face, &is_skin));
    eprintln!(
        "centre column rows {top}..{bottom}: crown hair fraction {hair_top:.2}, face skin fraction {skin_face:.2}"
    );
    assert!(hair_top > 0.7, "crown is not hair-coloured: {:?}", &crown[..crown.len().min(5)]);
    assert!(skin_face > 0.7, "face is not skin-coloured: {:?}", &face[..face.len().min(5)]);
}
