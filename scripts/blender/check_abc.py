"""Imports an Alembic groom into Blender (the bpy module) and compares it with what was written.

Usage: python3 check_abc.py HAIR.abc EXPECTED.json

EXPECTED.json maps each curves object's name to {"counts": [...], "points": [x, y, z, ...]}
in metres and in the file's axes (+Y up). Blender's Alembic importer turns file (x, y, z)
into its own (x, -z, y) (Z up); the file is in centimetres, and Blender's import scale
applies to transforms only (our curves have none), so the points arrive in centimetres:
Blender (x, y, z) = 100 * (x, -z, y) of ours, the conversion checked here (to 1e-5 m).
Exits non-zero with a message on any mismatch.
"""
import json
import sys

import bpy

path, expected_path = sys.argv[1], sys.argv[2]
with open(expected_path) as f:
    expected = json.load(f)

bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.wm.alembic_import(filepath=path)
assert result == {"FINISHED"}, result

curves = {o.name: o for o in bpy.data.objects if o.type == "CURVES"}
assert sorted(curves) == sorted(expected), f"objects {sorted(curves)} != {sorted(expected)}"
worst = 0.0
for name, want in expected.items():
    ob = curves[name]
    data = ob.data
    counts = [c.points_length for c in data.curves]
    assert counts == want["counts"], f"{name}: curve sizes differ ({len(counts)} curves vs {len(want['counts'])})"
    assert len(data.points) == sum(want["counts"]), name
    m = ob.matrix_world
    flat = want["points"]
    for i, p in enumerate(data.points):
        q = (m @ p.position) / 100.0
        x, y, z = flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]
        d = max(abs(q[0] - x), abs(q[1] + z), abs(q[2] - y))
        worst = max(worst, d)
        assert d <= 1e-5, f"{name}: point {i} at {tuple(q)} but expected {(x, -z, y)} (off by {d})"
    radius = data.attributes.get("radius")
    if "radius" in want and radius is not None:
        r = [v.value / 100.0 for v in radius.data]
        w = want["radius"]
        assert len(r) == len(w) and all(abs(a - b) <= 1e-7 for a, b in zip(r, w)), f"{name}: radius {r[:3]} vs {w[:3]}"
print(f"blender {bpy.app.version_string}: {len(curves)} curves objects, worst position error {worst:.2e} m")
