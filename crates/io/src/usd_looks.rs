//! Materials for the stages [`crate::usda`] writes, so Blender (and other USD importers)
//! turn them into shaders on import: a `Looks` scope with one `UsdPreviewSurface` material
//! for the skin and one for the hair, bound to the `Head` mesh and the `Hair` curves with
//! `material:binding` (`MaterialBindingAPI`).
//!
//! The materials carry constant colours (the mean linear colour of the head's vertex
//! colours, and of the strands); the per-vertex and per-strand colours stay on the prims as
//! `primvars:displayColor` for tools that shade with them (the Blender script does).

use crate::fmt::push_f32;

/// Roughness of the skin material (a soft, non-metallic dielectric).
const SKIN_ROUGHNESS: f32 = 0.5;
/// Roughness of the hair material (keratin's cuticle is glossier than skin).
const HAIR_ROUGHNESS: f32 = 0.35;

/// The mean of `colours` (linear RGB), or `None` when there are none.
pub(crate) fn mean(colours: &[[f32; 3]]) -> Option<[f32; 3]> {
    if colours.is_empty() {
        return None;
    }
    let mut s = [0f64; 3];
    for c in colours {
        (0..3).for_each(|k| s[k] += f64::from(c[k]));
    }
    Some(s.map(|v| (v / colours.len() as f64) as f32))
}

/// The prim's metadata and binding: `def <kind> "<name>" (MaterialBindingAPI) {` plus the
/// `rel material:binding` line, opening the prim's body.
pub(crate) fn push_bound_def(out: &mut String, kind: &str, name: &str, root: &str, material: &str) {
    out.push_str(&format!(
        "    def {kind} \"{name}\" (\n        prepend apiSchemas = [\"MaterialBindingAPI\"]\n    )\n    {{\n        \
         rel material:binding = </{root}/Looks/{material}>\n"
    ));
}

fn push_material(out: &mut String, root: &str, name: &str, diffuse: [f32; 3], roughness: f32) {
    out.push_str(&format!(
        "        def Material \"{name}\"\n        {{\n            \
         token outputs:surface.connect = </{root}/Looks/{name}/Surface.outputs:surface>\n\n            \
         def Shader \"Surface\"\n            {{\n                uniform token info:id = \"UsdPreviewSurface\"\n                \
         color3f inputs:diffuseColor = ("
    ));
    for (k, c) in diffuse.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        push_f32(out, c.clamp(0.0, 1.0));
    }
    out.push_str(")\n                float inputs:metallic = 0\n                float inputs:roughness = ");
    push_f32(out, roughness);
    out.push_str("\n                token outputs:surface\n            }\n        }\n");
}

/// The `Looks` scope with the materials of the prims that exist.
pub(crate) fn push_looks(out: &mut String, root: &str, skin: Option<[f32; 3]>, hair: Option<[f32; 3]>) {
    if skin.is_none() && hair.is_none() {
        return;
    }
    out.push_str("\n    def Scope \"Looks\"\n    {\n");
    if let Some(c) = skin {
        push_material(out, root, "Skin", c, SKIN_ROUGHNESS);
    }
    if let Some(c) = hair {
        if skin.is_some() {
            out.push('\n');
        }
        push_material(out, root, "Hair", c, HAIR_ROUGHNESS);
    }
    out.push_str("    }\n");
}
