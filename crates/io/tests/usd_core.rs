//! Validates our `.usda` output with Pixar's USD (`pip install usd-core`).
//!
//! Runs when `python3 -c 'import pxr'` works; otherwise prints that it was skipped. Set
//! `STRANDHEAD_REQUIRE_USD=1` (CI does) to make a missing `pxr` a failure instead.

use glam::Vec3;
use std::process::Command;
use strandhead_geom::{StrandSet, TriMesh};
use strandhead_io::*;

fn have_pxr() -> bool {
    Command::new("python3").args(["-c", "import pxr"]).output().map(|o| o.status.success()).unwrap_or(false)
}

const CHECK: &str = r#"
import sys
from pxr import Usd, UsdGeom, Sdf
path, n_curves, n_points, n_faces = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
layer = Sdf.Layer.FindOrOpen(path)
assert layer is not None, "layer did not open"
stage = Usd.Stage.Open(path)
assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
root = stage.GetDefaultPrim()
assert root and root.GetPath() == Sdf.Path("/Avatar"), root
curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/Avatar/Hair"))
assert curves, "no curves"
assert curves.GetTypeAttr().Get() == "linear"
counts = curves.GetCurveVertexCountsAttr().Get()
pts = curves.GetPointsAttr().Get()
assert len(counts) == n_curves and sum(counts) == len(pts) == n_points, (len(counts), len(pts))
assert all(c >= 2 for c in counts)
widths = curves.GetWidthsAttr().Get()
assert len(widths) == n_points and curves.GetWidthsInterpolation() == UsdGeom.Tokens.vertex
api = UsdGeom.PrimvarsAPI(curves)
st = api.GetPrimvar("st")
assert st.GetInterpolation() == UsdGeom.Tokens.uniform and len(st.Get()) == n_curves
assert st.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
col = curves.GetDisplayColorPrimvar()
assert col.GetInterpolation() == UsdGeom.Tokens.uniform and len(col.Get()) == n_curves
# Both ends of the piecewise sRGB curve: sRGB 0.5 must arrive as linear 0.214.
assert abs(col.Get()[0][0] - 0.21404114) < 1e-5, col.Get()[0]
ext = curves.GetExtentAttr().Get()
lo = [min(p[k] for p in pts) for k in range(3)]
hi = [max(p[k] for p in pts) for k in range(3)]
assert all(abs(ext[0][k] - lo[k]) < 1e-6 and abs(ext[1][k] - hi[k]) < 1e-6 for k in range(3)), ext
mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Avatar/Head"))
assert mesh
fvc = mesh.GetFaceVertexCountsAttr().Get()
fvi = mesh.GetFaceVertexIndicesAttr().Get()
mp = mesh.GetPointsAttr().Get()
assert len(fvc) == n_faces and len(fvi) == 3 * n_faces and max(fvi) < len(mp)
ok, why = UsdGeom.Mesh.ValidateTopology(fvi, fvc, len(mp))
assert ok, why
assert len(mesh.GetNormalsAttr().Get()) == len(mp) and mesh.GetNormalsInterpolation() == UsdGeom.Tokens.vertex
assert len(mesh.GetDisplayColorPrimvar().Get()) == len(mp)
from pxr import UsdShade
for prim, want in ((mesh, "/Avatar/Looks/Skin"), (curves, "/Avatar/Looks/Hair")):
    mat, _ = UsdShade.MaterialBindingAPI(prim.GetPrim()).ComputeBoundMaterial()
    assert mat and mat.GetPath() == Sdf.Path(want), (prim.GetPath(), mat)
    shader = mat.ComputeSurfaceSource()[0]
    assert shader.GetIdAttr().Get() == "UsdPreviewSurface", shader
    assert shader.GetInput("diffuseColor").Get() is not None
print("usd-core validated", path)
"#;

#[test]
fn usda_output_opens_in_usd_core() {
    if !have_pxr() {
        assert!(
            std::env::var("STRANDHEAD_REQUIRE_USD").map(|v| v != "1").unwrap_or(true),
            "STRANDHEAD_REQUIRE_USD=1 but python3 cannot import pxr (pip install usd-core)"
        );
        eprintln!("skipped: python3 cannot import pxr (pip install usd-core to run this check)");
        return;
    }
    let mut s = StrandSet::new();
    for i in 0..40 {
        let n = [2usize, 0, 7, 100, 1][i % 5];
        s.push_strand_iter(
            (0..n).map(|j| Vec3::new(0.01 * i as f32, 1.8 - 0.004 * j as f32, 0.002 * (j as f32).sin())),
        );
    }
    let n = s.num_strands();
    let mut g = Groom::new(s);
    g.colors = Some(StrandColors { rgb: vec![[0.5, 0.3, 0.1]; n], space: ColorSpace::Srgb });
    g.widths = Some((0..n).map(|i| 6e-5 + 1e-7 * i as f32).collect());
    g.root_uv = Some((0..n).map(|i| [i as f32 / n as f32, 0.5]).collect());
    let head = TriMesh::new(
        vec![Vec3::new(0.0, 1.6, 0.0), Vec3::new(0.1, 1.6, 0.0), Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.1)],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    );
    let normals = head.vertex_normals();
    let skin = vec![[0.8, 0.6, 0.5]; 4];
    let mesh = UsdMesh {
        name: "Head",
        mesh: &head,
        normals: Some(&normals),
        colors: Some(VertexColors { rgb: &skin, space: ColorSpace::Srgb }),
    };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("avatar.usda");
    write_usda_scene(&p, Some(&mesh), Some(&g), &UsdOptions::default()).unwrap();
    let kept = g.strands.iter().filter(|s| s.len() >= 2).count();
    let kept_points: usize = g.strands.iter().filter(|s| s.len() >= 2).map(|s| s.len()).sum();
    let out = Command::new("python3")
        .args(["-c", CHECK, p.to_str().unwrap(), &kept.to_string(), &kept_points.to_string(), "4"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "usd-core rejected the file:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
