//! Imports our `.abc` groom into Blender 4.2 (the `bpy` wheel, `pip install bpy==4.2.0`) and
//! checks curve and point counts and positions (to 1e-5 m, after the documented axis
//! conversion: Blender's (x, -z, y) from the file's (x, y, z), in the file's centimetres).
//!
//! Runs when `python3 -c 'import bpy'` works; otherwise prints that it was skipped. Set
//! `STRANDHEAD_REQUIRE_BLENDER=1` (CI does) to make a missing `bpy` a failure instead.

use glam::Vec3;
use std::fmt::Write;
use std::path::Path;
use std::process::Command;
use strandhead_geom::StrandSet;
use strandhead_io::alembic::{AbcOptions, GroomGroup};
use strandhead_io::*;

fn have_bpy() -> bool {
    Command::new("python3").args(["-c", "import bpy"]).output().map(|o| o.status.success()).unwrap_or(false)
}

fn wavy(n: usize, y0: f32, phase: f32) -> StrandSet {
    let mut s = StrandSet::new();
    for i in 0..n {
        let a = i as f32 * 0.37 + phase;
        let len = 4 + (i * 7) % 29;
        s.push_strand_iter((0..len).map(|j| {
            let t = j as f32 * 0.01;
            Vec3::new(0.09 * a.cos(), y0 - t, 0.09 * a.sin() + 0.003 * (40.0 * t).sin())
        }));
    }
    s
}

fn expected_json(objs: &[(&str, &StrandSet, f32)]) -> String {
    let mut out = String::from("{");
    for (k, (name, s, width)) in objs.iter().enumerate() {
        let counts: Vec<String> = s.iter().map(|p| p.len().to_string()).collect();
        let pts: Vec<String> = s.points().iter().flat_map(|p| p.to_array()).map(|x| format!("{x:e}")).collect();
        let radius: Vec<String> = (0..s.num_points()).map(|_| format!("{:e}", width / 2.0)).collect();
        let sep = if k == 0 { "" } else { "," };
        write!(
            out,
            "{sep}\"{name}\":{{\"counts\":[{}],\"points\":[{}],\"radius\":[{}]}}",
            counts.join(","),
            pts.join(","),
            radius.join(",")
        )
        .unwrap();
    }
    out.push('}');
    out
}

#[test]
fn hair_abc_imports_into_blender() {
    if !have_bpy() {
        assert!(
            std::env::var("STRANDHEAD_REQUIRE_BLENDER").map(|v| v != "1").unwrap_or(true),
            "STRANDHEAD_REQUIRE_BLENDER=1 but python3 cannot import bpy (pip install bpy==4.2.0)"
        );
        eprintln!("skipped: python3 cannot import bpy (pip install bpy==4.2.0 to run this check)");
        return;
    }
    let scalp = wavy(120, 1.75, 0.0);
    let guides = wavy(12, 1.76, 0.2);
    let brows = wavy(30, 1.62, 1.0);
    let n = scalp.num_strands();
    let mut g = Groom::new(scalp.clone());
    g.widths = Some(vec![8e-5; n]);
    g.colors = Some(StrandColors { rgb: vec![[0.2, 0.1, 0.05]; n], space: ColorSpace::Srgb });
    g.root_uv = Some((0..n).map(|i| [i as f32 / n as f32, 0.5]).collect());
    let groups = vec![
        GroomGroup { name: "scalp".into(), groom: g, guides: Some(guides.clone()) },
        GroomGroup { name: "eyebrows".into(), groom: Groom::new(brows.clone()), guides: None },
    ];
    let dir = tempfile::tempdir().unwrap();
    let abc = dir.path().join("hair.abc");
    let opts = AbcOptions::default();
    write_abc_groups(&abc, &groups, &opts).unwrap();
    // Blender's radius is half the width (compared in metres).
    let json = expected_json(&[
        ("scalp", &scalp, 8e-5),
        ("scalp_guides", &guides, opts.default_width),
        ("eyebrows", &brows, opts.default_width),
    ]);
    let exp = dir.path().join("expected.json");
    std::fs::write(&exp, json).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/blender/check_abc.py");
    let out = Command::new("python3").arg(&script).arg(&abc).arg(&exp).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "Blender import check failed:\n{text}");
    assert!(text.contains("worst position error"), "{text}");
    eprintln!("{}", text.lines().filter(|l| l.starts_with("blender")).collect::<Vec<_>>().join("\n"));
}
