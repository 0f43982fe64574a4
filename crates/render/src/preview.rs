//! Preview pictures of a head with strand hair: the scene (head mesh + prism strands with a
//! root→tip colour ramp and a brightness of their own), the orbit cameras that frame it, and
//! shaded views of it. Every preview of the project (generate's preview.png and
//! turntable.gif, `render`, `hair`, `simulate`'s motion.gif) is drawn through this module.

use crate::camera::{orbit_eye, Camera};
use crate::image::{srgb_to_linear, Image};
use crate::passes::{render_pass, Pass};
use crate::scene::{Material, Scene};
use crate::{RenderError, Topology};
use glam::Vec3;
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_geom::{StrandSet, TriMesh};

/// The four views of preview.png: front, left, back, right (azimuth, elevation in degrees).
pub const FOUR_VIEWS: [(f32, f32); 4] = [(0.0, 0.0), (90.0, 0.0), (180.0, 0.0), (-90.0, 0.0)];

/// A camera orbiting the scene's bounding sphere so that it fills most of the frame.
pub fn view_camera(center: Vec3, radius: f32, az: f32, el: f32) -> Camera {
    let fovy = 30.0f32;
    let dist = radius * 1.08 / (0.5 * fovy).to_radians().sin();
    let el = el.clamp(-89.9, 90.0);
    let eye = center + orbit_eye(az, el, dist);
    Camera::look_at(eye, center, fovy, dist - 2.0 * radius, dist + 2.0 * radius)
}

/// Brightness per strand in 0.75–1.15 (deterministic), so a groom does not shade as one
/// sheet and neighbouring strands stay apart (light colours, silver and blond, saturate
/// in the tone curve and need the darker side).
pub fn strand_jitter(i: usize) -> f32 {
    0.75 + 0.4 * hash_unit(i, 0)
}

/// Deterministic hash of (strand, channel) → [0, 1).
fn hash_unit(i: usize, k: u32) -> f32 {
    let x = (i as u32).wrapping_mul(2_654_435_761) ^ k.wrapping_mul(0x85eb_ca6b);
    let x = (x ^ (x >> 15)).wrapping_mul(0x2c1b_3c6d);
    (x >> 8) as f32 / (1 << 24) as f32
}

/// Strands drawn by previews of a subset of a groom (generate draws an evenly spread few
/// thousand of the dense strands): below this count every strand gets child strands.
const PREVIEW_DRAWN_STRANDS: usize = 7500;

/// Adds child strands next to each strand (as hair renderers interpolate children around
/// guides) until about [`PREVIEW_DRAWN_STRANDS`] are drawn, at most 2 per strand (the
/// cost grows with the count): each follows its parent, offset sideways (up to ±reach) and
/// away from `center` (never toward the head, up to reach), reach 2–5 mm at the tip, growing
/// from 0 at the root as t²: at most √2 · 5 mm from the parent.
/// Returns the strands (parents first) and the parent index of each.
fn with_children(strands: &StrandSet, center: Vec3) -> (StrandSet, Vec<usize>) {
    let n = strands.num_strands();
    let children = (PREVIEW_DRAWN_STRANDS / n.max(1)).saturating_sub(1).min(2);
    let mut out = StrandSet::with_capacity(n * (1 + children), strands.points().len() * (1 + children));
    let mut parent: Vec<usize> = (0..n).collect();
    for i in 0..n {
        out.push_strand(strands.strand(i));
    }
    for c in 0..children {
        for i in 0..n {
            let s = strands.strand(i);
            let last = (s.len() - 1).max(1) as f32;
            let id = (c + 1) * n + i;
            let (side_amount, out_amount) = (2.0 * hash_unit(id, 1) - 1.0, hash_unit(id, 2));
            let reach = 0.002 + 0.003 * hash_unit(id, 3);
            out.push_strand_iter(s.iter().enumerate().map(|(j, &p)| {
                let tangent = (s[(j + 1).min(s.len() - 1)] - s[j.saturating_sub(1)]).normalize_or_zero();
                let away = p - center;
                let away = (away - tangent * away.dot(tangent)).normalize_or_zero();
                let side = tangent.cross(away);
                let t = j as f32 / last;
                p + (side * side_amount + away * out_amount) * (reach * t * t)
            }));
            parent.push(i);
        }
    }
    (out, parent)
}

/// Prism radius for previews: DESIGN's w = sqrt(A_scalp / (π N)), with the scalp area
/// taken as 0.035 m² when the caller does not say, kept within 0.2–2 mm.
pub fn preview_radius(n: usize) -> f32 {
    (0.035 / (std::f32::consts::PI * n.max(1) as f32)).sqrt().clamp(0.0002, 0.002)
}

/// Strands with at least two points, resampled to a uniform point count where they differ.
fn drawable(strands: &StrandSet) -> StrandSet {
    let strands = strands.filter(|_, s| s.len() >= 2);
    match strands.uniform_points() {
        Some(_) => strands,
        None if strands.is_empty() => strands,
        None => strands.resample(100),
    }
}

/// A scene of a head mesh (sRGB skin colour) and strands with a linear-RGB colour per
/// strand at its root and at its tip (interpolated along it; strand `i` takes colour
/// `i % len`, so one colour colours them all); returns it with the centre and radius to frame.
pub fn hair_scene(
    head: &TriMesh,
    skin_srgb: [f32; 3],
    strands: &StrandSet,
    root_linear: &[[f32; 3]],
    tip_linear: &[[f32; 3]],
) -> Result<(Scene, Vec3, f32), RenderError> {
    let mut scene = Scene::new();
    if !head.positions.is_empty() {
        scene.add_mesh("head", Material::Skin, head, Vec3::from_array(skin_srgb.map(srgb_to_linear)));
    }
    let strands = drawable(strands);
    if !strands.is_empty() {
        let center = head.bounds().or_else(|| strands.bounds()).map_or(Vec3::ZERO, |(lo, hi)| 0.5 * (lo + hi));
        let (strands, parent) = with_children(&strands, center);
        // Thinner than the covering rule: the children fill the gaps, and strands a pixel or
        // less wide read as hair where 4 mm tubes read as noodles.
        let radius = 0.7 * preview_radius(strands.num_strands());
        let mesh = prism::prismatize(&strands, Radius::Uniform(radius), &PrismConfig { sides: 4, center })
            .map_err(|e| RenderError::Invalid(format!("hair prisms: {e}")))?;
        let start = scene.albedo.len();
        scene.add_strands("hair", &mesh, strands.points(), &[Vec3::splat(0.1)]);
        // Per-vertex colour: the parent strand's root→tip ramp at the vertex's position along
        // it, a brightness of its own per drawn strand.
        let n = root_linear.len().min(tip_linear.len());
        if n > 0 {
            for (k, (&s, _)) in mesh.strand_ids().iter().zip(mesh.point_indices()).enumerate() {
                let p = parent[s as usize];
                let (r, t) = (root_linear[p % n], tip_linear[p % n]);
                let a = scene.along[start + k];
                let c = Vec3::from_array(r).lerp(Vec3::from_array(t), a);
                scene.albedo[start + k] = c * strand_jitter(s as usize);
            }
        }
    }
    let (c, r) = scene.bounding_sphere().ok_or_else(|| RenderError::Invalid("nothing to draw".into()))?;
    Ok((scene, c, r.max(1e-3)))
}

/// Every k-th strand of `strands` so that at most `max` remain (evenly spread over the
/// scalp when the strands are stored in root order); returns them and their indices.
pub fn stride_subset(strands: &StrandSet, max: usize) -> (StrandSet, Vec<usize>) {
    let n = strands.num_strands();
    let step = n.div_ceil(max.max(1)).max(1);
    let keep: Vec<usize> = (0..n).step_by(step).collect();
    let mut sub = StrandSet::with_capacity(keep.len(), keep.len() * strands.uniform_points().unwrap_or(100));
    for &i in &keep {
        sub.push_strand(strands.strand(i));
    }
    (sub, keep)
}

/// Shaded views of a scene at (azimuth, elevation) degrees, `size` pixels square.
pub fn shaded_views(
    scene: &Scene,
    center: Vec3,
    radius: f32,
    views: &[(f32, f32)],
    size: usize,
) -> Result<Vec<Image>, RenderError> {
    let topo = Topology::new(&scene.faces);
    views
        .iter()
        .map(|&(az, el)| render_pass(scene, &topo, &view_camera(center, radius, az, el), Pass::Shaded, size))
        .collect()
}

/// `frames` views around the scene at 8° elevation, for a turntable GIF.
pub fn turntable_views(frames: usize) -> Vec<(f32, f32)> {
    (0..frames).map(|k| (360.0 * k as f32 / frames.max(1) as f32, 8.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Children stay beside their parent: no child is further than √2 · 5 mm (the largest
    /// sideways and outward offsets together) from its parent at any point, and the root
    /// points coincide.
    #[test]
    fn children_follow_their_parent() {
        let strands =
            crate::shapes::groom_on_ellipsoid(Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.08, 0.1, 0.09), 300, 30, 3);
        let (all, parent) = with_children(&strands, Vec3::new(0.0, 1.7, 0.0));
        assert_eq!((all.num_strands(), parent.len()), (900, 900));
        for (i, &k) in parent.iter().enumerate() {
            let (c, p) = (all.strand(i), strands.strand(k));
            assert!(c[0].distance(p[0]) < 1e-6);
            let far = c.iter().zip(p).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
            assert!(far <= 0.005 * std::f32::consts::SQRT_2 + 1e-5, "strand {i}: {far}");
        }
    }

    /// The hair colour reaches the picture: a red groom makes the front view redder than a
    /// blue one, and an empty scene is an error rather than a blank picture.
    #[test]
    fn strand_colours_reach_the_picture() {
        let head = crate::shapes::standin_head();
        let strands =
            crate::shapes::groom_on_ellipsoid(Vec3::new(0.0, 1.62, 0.0), Vec3::new(0.08, 0.1, 0.09), 400, 20, 1);
        let mean_red_minus_blue = |c: [f32; 3]| {
            let (s, ctr, r) = hair_scene(&head, [0.8, 0.6, 0.5], &strands, &[c], &[c]).unwrap();
            let img = &shaded_views(&s, ctr, r, &FOUR_VIEWS[..1], 64).unwrap()[0];
            let px = img.to_rgb8();
            px.chunks(3).map(|p| p[0] as f64 - p[2] as f64).sum::<f64>()
        };
        assert!(mean_red_minus_blue([0.6, 0.02, 0.02]) > mean_red_minus_blue([0.02, 0.02, 0.6]));
        assert!(hair_scene(&TriMesh::default(), [0.0; 3], &StrandSet::new(), &[], &[]).is_err());
    }

    #[test]
    fn stride_subset_keeps_at_most_max() {
        let strands = crate::shapes::groom_on_ellipsoid(Vec3::ZERO, Vec3::ONE, 1001, 5, 1);
        let (sub, keep) = stride_subset(&strands, 100);
        assert!(sub.num_strands() <= 100 && sub.num_strands() >= 90, "{}", sub.num_strands());
        assert_eq!(keep.len(), sub.num_strands());
        assert_eq!(sub.strand(1), strands.strand(keep[1]));
    }
}
