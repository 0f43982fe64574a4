//! Validates the animated `.usda` (usda_anim) with Pixar's USD (`pip install usd-core`).
//! Skipped unless `python3 -c 'import pxr'` works; `STRANDHEAD_REQUIRE_USD=1` makes a
//! missing `pxr` a failure.

use glam::{Mat4, Quat, Vec3};
use std::process::Command;
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_io::{write_curve_animation, AnimatedMesh, CurveAnimation};

const CHECK: &str = r#"
import sys
from pxr import Usd, UsdGeom, Gf
path, n_frames, n_curves, n_points = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
stage = Usd.Stage.Open(path)
assert stage.GetStartTimeCode() == 0 and stage.GetEndTimeCode() == n_frames - 1
assert stage.GetTimeCodesPerSecond() == 24
assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/Avatar/Hair"))
pts = curves.GetPointsAttr()
times = pts.GetTimeSamples()
assert len(times) == n_frames, times
assert len(curves.GetCurveVertexCountsAttr().Get()) == n_curves
for t in times:
    assert len(pts.Get(t)) == n_points
# Frame 2 moved every point by +2 cm in x (1 µm rounding).
p0, p2 = pts.Get(0), pts.Get(2)
assert all(abs(p2[i][0] - p0[i][0] - 0.02) < 3e-6 for i in range(n_points))
xf = UsdGeom.Xformable(stage.GetPrimAtPath("/Avatar/Head"))
assert len(xf.GetTimeSamples()) == n_frames
# The head's local-to-world at frame 2 is a 0.2 rad turn about y through the origin.
m = xf.ComputeLocalToWorldTransform(2)
v = m.Transform(Gf.Vec3d(1, 0, 0))
import math
assert abs(v[0] - math.cos(0.2)) < 1e-5 and abs(v[2] + math.sin(0.2)) < 1e-5, v
mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Avatar/Head/Mesh"))
ok, why = UsdGeom.Mesh.ValidateTopology(mesh.GetFaceVertexIndicesAttr().Get(), mesh.GetFaceVertexCountsAttr().Get(), len(mesh.GetPointsAttr().Get()))
assert ok, why
print("usd-core validated", path)
"#;

#[test]
fn animated_usda_opens_and_plays_in_usd_core() {
    let have = Command::new("python3").args(["-c", "import pxr"]).output().map(|o| o.status.success()).unwrap_or(false);
    if !have {
        assert!(
            std::env::var("STRANDHEAD_REQUIRE_USD").map(|v| v != "1").unwrap_or(true),
            "STRANDHEAD_REQUIRE_USD=1 but python3 cannot import pxr (pip install usd-core)"
        );
        eprintln!("skipped: python3 cannot import pxr");
        return;
    }
    let mut s = StrandSet::new();
    for i in 0..12 {
        s.push_strand_iter((0..(3 + i % 5)).map(|j| Vec3::new(0.01 * i as f32, 1.8 - 0.01 * j as f32, 0.0)));
    }
    let frames: Vec<Vec<Vec3>> =
        (0..5).map(|f| s.points().iter().map(|p| *p + Vec3::X * (0.01 * f as f32)).collect()).collect();
    let head = TriMesh::new(
        vec![Vec3::new(0.0, 1.6, 0.0), Vec3::new(0.1, 1.6, 0.0), Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.1)],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    );
    let transforms: Vec<Mat4> = (0..5).map(|f| Mat4::from_quat(Quat::from_rotation_y(0.1 * f as f32))).collect();
    let anim = CurveAnimation {
        strands: &s,
        frames: &frames,
        fps: 24.0,
        width: 1e-4,
        colors: None,
        root_name: "Avatar",
        head: Some(AnimatedMesh {
            mesh: &head,
            normals: None,
            color_srgb: Some([0.8, 0.6, 0.5]),
            transforms: &transforms,
        }),
    };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("anim.usda");
    write_curve_animation(&p, &anim).unwrap();
    let out = Command::new("python3")
        .args(["-c", CHECK, p.to_str().unwrap(), "5", &s.num_strands().to_string(), &s.num_points().to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "usd-core rejected the animation:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
