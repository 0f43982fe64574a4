"""Opens a strandhead output folder in Blender and shades it: the script behind
`strandhead blender OUT_DIR [--render out.png]`, run with Blender's Python (`blender -b -P`)
or with the bpy wheel (`python3 render_groom.py ...`, `pip install bpy==4.2.0`).

What it does:
- imports OUT_DIR/hair.usda (the head mesh and the hair curves, Y-up metres; Blender turns
  the stage Z-up);
- skin: Principled BSDF whose base colour is the head's `displayColor` attribute;
- hair: a Principled Hair BSDF (Chiang) in melanin mode per hair group, from spec.json's
  colour (melanin, melanin redness, dye tint), roughness 0.3, radial roughness 0.3, coat 0,
  and a per-strand random melanin variation (Random Color) as our colour model has;
- a key, a fill and a rim light, a camera on the front view (the face looks down file +Z,
  Blender -Y);
- optionally renders a Cycles still (CPU) and saves the .blend.

Usage: render_groom.py OUT_DIR [--render PNG] [--samples N] [--size PX] [--view front|three-quarter]
                       [--save-blend FILE]
"""
import argparse
import json
import math
import os
import sys

import bpy
from mathutils import Vector

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("out_dir")
p.add_argument("--render", help="write a Cycles still to this PNG")
p.add_argument("--samples", type=int, default=64)
p.add_argument("--size", type=int, default=512)
p.add_argument("--view", choices=["front", "three-quarter"], default="three-quarter")
p.add_argument("--save-blend", help="save the shaded scene as a .blend")
argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
a = p.parse_args(argv)


def fail(msg):
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(2)


usda = os.path.join(a.out_dir, "hair.usda")
spec_path = os.path.join(a.out_dir, "spec.json")
for f in (usda, spec_path):
    if not os.path.isfile(f):
        fail(f"{f} does not exist (is {a.out_dir} a strandhead output folder?)")
with open(spec_path) as f:
    spec = json.load(f)
colour = spec.get("hair", {}).get("color", {})
if "melanin" not in colour:
    fail(f"{spec_path} has no hair.color.melanin")

bpy.ops.wm.read_factory_settings(use_empty=True)
if bpy.ops.wm.usd_import(filepath=usda) != {"FINISHED"}:
    fail(f"Blender could not import {usda}")

meshes = [o for o in bpy.data.objects if o.type == "MESH"]
hair = [o for o in bpy.data.objects if o.type == "CURVES"]
if not meshes and not hair:
    fail(f"{usda} holds no mesh and no curves")


def skin_material():
    m = bpy.data.materials.new("Skin")
    m.use_nodes = True
    nt = m.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    attr = nt.nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "displayColor"
    nt.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.5
    bsdf.inputs["Subsurface Weight"].default_value = 0.15
    bsdf.inputs["Subsurface Radius"].default_value = (0.01, 0.004, 0.002)
    return m


def hair_material(name):
    m = bpy.data.materials.new(f"Hair_{name}")
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    h = nt.nodes.new("ShaderNodeBsdfHairPrincipled")
    h.parametrization = "MELANIN"
    h.inputs["Melanin"].default_value = float(colour["melanin"])
    h.inputs["Melanin Redness"].default_value = float(colour.get("melanin_redness", 0.0))
    tint = colour.get("tint_srgb")
    if tint:
        # The tint input is a linear colour.
        lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in tint]
        h.inputs["Tint"].default_value = (*lin, 1.0)
    h.inputs["Roughness"].default_value = 0.3
    h.inputs["Radial Roughness"].default_value = 0.3
    h.inputs["Coat"].default_value = 0.0
    h.inputs["Random Color"].default_value = 0.1
    h.inputs["Random Roughness"].default_value = 0.1
    nt.links.new(h.outputs["BSDF"], out.inputs["Surface"])
    return m


skin = skin_material()
for o in meshes:
    o.data.materials.clear()
    o.data.materials.append(skin)
for o in hair:
    o.data.materials.clear()
    o.data.materials.append(hair_material(o.name))

# Bounds of everything, in world space.
lo, hi = Vector((1e9, 1e9, 1e9)), Vector((-1e9, -1e9, -1e9))
bpy.context.view_layer.update()
for o in meshes + hair:
    for c in o.bound_box:
        w = o.matrix_world @ Vector(c)
        lo = Vector(map(min, lo, w))
        hi = Vector(map(max, hi, w))
centre = (lo + hi) / 2
size = max(hi - lo)

scene = bpy.context.scene
cam_data = bpy.data.cameras.new("Camera")
cam_data.lens = 85
cam = bpy.data.objects.new("Camera", cam_data)
scene.collection.objects.link(cam)
scene.camera = cam
# Front: the face looks down Blender -Y. Three-quarter: 35 degrees to the face's left.
yaw = 0.0 if a.view == "front" else math.radians(35)
fov = 2 * math.atan(cam_data.sensor_width / (2 * cam_data.lens))
dist = 0.62 * size / math.tan(fov / 2)
cam.location = centre + Vector((dist * math.sin(yaw), -dist * math.cos(yaw), 0.05 * size))
cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()


def light(name, kind, energy, offset, size_m):
    d = bpy.data.lights.new(name, kind)
    d.energy = energy
    if kind == "AREA":
        d.size = size_m
    o = bpy.data.objects.new(name, d)
    o.location = centre + Vector(offset) * size
    o.rotation_euler = (centre - o.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(o)


light("Key", "AREA", 8.0, (-1.5, -2.5, 1.6), 0.6)
light("Fill", "AREA", 3.0, (2.0, -2.0, 0.2), 0.8)
light("Rim", "AREA", 12.0, (0.5, 2.5, 2.0), 0.5)
world = bpy.data.worlds.new("World")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.05, 0.05, 0.055, 1.0)
world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
scene.world = world

scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = a.samples
scene.cycles.seed = 0
scene.cycles.use_denoising = False
scene.render.resolution_x = scene.render.resolution_y = a.size
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "PNG"
scene.view_settings.view_transform = "Standard"

n_curves = sum(len(o.data.curves) for o in hair)
print(f"scene: {len(meshes)} meshes, {len(hair)} hair groups, {n_curves} strands; "
      f"melanin {colour['melanin']}, redness {colour.get('melanin_redness', 0.0)}")
if a.save_blend:
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(a.save_blend))
    print(f"saved {a.save_blend}")
if a.render:
    scene.render.filepath = os.path.abspath(a.render)
    bpy.ops.render.render(write_still=True)
    print(f"rendered {a.render} ({a.size} px, {a.samples} samples)")
