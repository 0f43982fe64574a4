//! The render passes as images: normal ((n + 1)/2 on black, antialiased), depth (1/z,
//! min–max normalised inside the mask, black background, 3 channels), mask, albedo, and a
//! shaded preview (strand-tangent Kajiya–Kay hair with two shifted lobes over a wrap-lit
//! skin head; key / fill / rim lights, a shadow map from the key light for hair
//! self-shadowing, and screen-space ambient occlusion from the depth buffer).

use crate::antialias::{antialias, Topology};
use crate::camera::Camera;
use crate::diff::{depth_pass, mask, normal_map, Frame};
use crate::image::{linear_to_srgb, Image};
use crate::interpolate::interpolate;
use crate::raster::{pixel_ndc, RasterOptions};
use crate::scene::{Material, Scene};
use crate::RenderError;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Which pass to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    Shaded,
    Normal,
    Depth,
    Mask,
    Albedo,
}

impl std::str::FromStr for Pass {
    type Err = RenderError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "shaded" => Pass::Shaded,
            "normal" => Pass::Normal,
            "depth" => Pass::Depth,
            "mask" => Pass::Mask,
            "albedo" => Pass::Albedo,
            _ => return Err(RenderError::Invalid(format!("unknown pass {s:?} (shaded, normal, depth, mask, albedo)"))),
        })
    }
}

/// Renders `pass` of `scene` seen by `camera` as a `size × size` image. `topo` must be
/// [`Topology::new`] of `scene.faces` (build it once per scene).
pub fn render_pass(
    scene: &Scene,
    topo: &Topology,
    camera: &Camera,
    pass: Pass,
    size: usize,
) -> Result<Image, RenderError> {
    let faces = &scene.faces;
    let opts = RasterOptions::default();
    match pass {
        Pass::Shaded => shaded(scene, camera, size, 2),
        Pass::Normal => {
            let f = Frame::new(camera, &scene.positions, faces, size, size, opts)?;
            let m = normal_map(&f, &scene.normals, faces, topo)?;
            Ok(Image::from_channels(size, size, 3, &m.image))
        }
        Pass::Mask => {
            let f = Frame::new(camera, &scene.positions, faces, size, size, opts)?;
            Ok(Image::from_channels(size, size, 1, &mask(&f, faces, topo)?.image))
        }
        Pass::Albedo => {
            let f = Frame::new(camera, &scene.positions, faces, size, size, opts)?;
            let a: Vec<f32> = scene.albedo.iter().flat_map(|c| c.to_array().map(linear_to_srgb)).collect();
            let img = interpolate(&a, 3, faces, &f.raster)?;
            let aa = antialias(&img, 3, &f.raster, &f.clip, faces, topo)?;
            Ok(Image::from_channels(size, size, 3, &aa.color))
        }
        Pass::Depth => {
            let f = Frame::new(camera, &scene.positions, faces, size, size, opts)?;
            let d = depth_pass(&f, faces, topo)?;
            Ok(Image::from_channels(size, size, 3, &d.image))
        }
    }
}

/// Depth as HumanNorm expects it, one channel and not antialiased: disparity 1/z (z =
/// distance along the view axis), min–max normalised over the covered pixels (near = 1), 0
/// on the background. [`crate::diff::depth_pass`] is the antialiased, differentiable,
/// 3-channel form that [`render_pass`] draws.
pub fn depth_map(frame: &Frame, faces: &[[u32; 3]]) -> Result<Vec<f32>, RenderError> {
    Ok(crate::diff::normalized_disparity(frame, faces)?.2)
}

#[derive(Clone, Copy)]
struct Light {
    dir: Vec3,
    color: Vec3,
}

/// Key-light shadow map: linear depth along the light's view axis per light pixel.
struct ShadowMap {
    camera: Camera,
    size: usize,
    depth: Vec<f32>,
    bias: f32,
}

impl ShadowMap {
    fn new(scene: &Scene, dir: Vec3, size: usize) -> Result<Option<Self>, RenderError> {
        let Some((c, r)) = scene.bounding_sphere() else { return Ok(None) };
        if r <= 0.0 {
            return Ok(None);
        }
        let dist = 4.0 * r;
        let fovy = 2.0 * (r / dist).asin().to_degrees() * 1.05;
        let camera = Camera::look_at(c + dir * dist, c, fovy, dist - 1.2 * r, dist + 1.2 * r);
        let f = Frame::new(&camera, &scene.positions, &scene.faces, size, size, RasterOptions::default())?;
        let w: Vec<f32> = f.clip.iter().map(|c| c.w).collect();
        let mut depth = interpolate(&w, 1, &scene.faces, &f.raster)?;
        for (d, &t) in depth.iter_mut().zip(&f.raster.tri) {
            if t == 0 {
                *d = f32::INFINITY;
            }
        }
        Ok(Some(Self { camera, size, depth, bias: 0.012 * r }))
    }

    /// Fraction of a 5×5 neighbourhood that sees `p` (1 = lit).
    fn visibility(&self, p: Vec3) -> f32 {
        let c = self.camera.view_proj() * p.extend(1.0);
        if c.w <= 0.0 {
            return 1.0;
        }
        let s = self.size as f32;
        let (x, y) = ((c.x / c.w * 0.5 + 0.5) * s, (0.5 - 0.5 * c.y / c.w) * s);
        let (cx, cy) = (x.floor() as i64, y.floor() as i64);
        let mut lit = 0;
        for dy in -2..=2 {
            for dx in -2..=2 {
                let (px, py) = (cx + dx, cy + dy);
                if px < 0 || py < 0 || px >= self.size as i64 || py >= self.size as i64 {
                    lit += 1;
                    continue;
                }
                if self.depth[py as usize * self.size + px as usize] + self.bias >= c.w {
                    lit += 1;
                }
            }
        }
        lit as f32 / 25.0
    }
}

fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Kajiya–Kay sine term of tangent `t` against direction `h`, raised to `p`.
fn kk(t: Vec3, h: Vec3, p: f32) -> f32 {
    let c = t.dot(h);
    (1.0 - c * c).max(0.0).sqrt().powf(p)
}

/// Exposure of the shaded preview. The three lights sum to ≈ 2.6 on a surface facing the
/// key; at 0.5 a white albedo still reads near white (sRGB ≈ 0.9) while a mid-tone albedo
/// shows close to its own value, as in a photograph exposed for an 18 % grey card (at 1.0
/// every mid-tone came out ≈ 1.6× too bright: chestnut read as copper, skin as chalk).
const PREVIEW_EXPOSURE: f32 = 0.5;

/// The shaded preview, rendered at `supersample`× and box-filtered down.
pub fn shaded(scene: &Scene, camera: &Camera, size: usize, supersample: usize) -> Result<Image, RenderError> {
    let ss = supersample.max(1);
    let s = size * ss;
    let frame = Frame::new(camera, &scene.positions, &scene.faces, s, s, RasterOptions::default())?;
    // One interleaved attribute buffer: position, normal, tangent, albedo, along, depth.
    const C: usize = 14;
    let mut attr = Vec::with_capacity(scene.positions.len() * C);
    for i in 0..scene.positions.len() {
        attr.extend_from_slice(&scene.positions[i].to_array());
        attr.extend_from_slice(&scene.normals[i].to_array());
        attr.extend_from_slice(&scene.tangents[i].to_array());
        attr.extend_from_slice(&scene.albedo[i].to_array());
        attr.push(scene.along[i]);
        attr.push(frame.clip[i].w);
    }
    let px = interpolate(&attr, C, &scene.faces, &frame.raster)?;
    // Lights are placed relative to the camera so every view is lit the same way.
    let fwd = (camera.target - camera.eye).normalize_or_zero();
    let right = fwd.cross(camera.up).normalize_or_zero();
    let up = right.cross(fwd);
    let toward = -fwd;
    let key =
        Light { dir: (-0.45 * right + 0.7 * up + 0.55 * toward).normalize(), color: Vec3::new(1.0, 0.97, 0.92) * 2.1 };
    let fill =
        Light { dir: (0.75 * right + 0.05 * up + 0.65 * toward).normalize(), color: Vec3::new(0.85, 0.9, 1.0) * 0.55 };
    let rim = Light { dir: (0.3 * right + 0.55 * up - 0.78 * toward).normalize(), color: Vec3::splat(0.9) };
    let ambient = Vec3::new(0.16, 0.17, 0.19);
    let shadow = ShadowMap::new(scene, key.dir, 1024)?;
    let radius = scene.bounding_sphere().map_or(1.0, |b| b.1);
    let ao = ambient_occlusion(&frame, &px, C, 14, radius, ss);
    let (w, h) = (s, s);
    let data: Vec<[f32; 3]> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let Some(t) = frame.raster.triangle(i) else {
                let y = (i / w) as f32 / h as f32;
                let g = 0.34 - 0.12 * y;
                return [g, g, g];
            };
            let a = &px[i * C..(i + 1) * C];
            let p = Vec3::from_slice(&a[0..3]);
            let n0 = Vec3::from_slice(&a[3..6]).normalize_or_zero();
            let tg = Vec3::from_slice(&a[6..9]).normalize_or_zero();
            let albedo = Vec3::from_slice(&a[9..12]);
            let along = a[12];
            let v = (camera.eye - p).normalize_or_zero();
            // Two-sided shading: face the normal toward the viewer.
            let n = if n0.dot(v) < 0.0 { -n0 } else { n0 };
            let material = scene.asset_of_face(t).map_or(Material::Plain, |k| scene.assets[k].material);
            let vis = shadow.as_ref().map_or(1.0, |sm| sm.visibility(p));
            let occ = ao[i];
            let mut c = Vec3::ZERO;
            match material {
                Material::Hair if tg != Vec3::ZERO => {
                    // Roots a little darker, as real hair is where strands overlap most.
                    let alb = albedo * (0.7 + 0.3 * along.sqrt());
                    let hair_vis = 0.3 + 0.7 * vis;
                    for (l, lit) in [(key, hair_vis), (fill, 0.5 + 0.5 * hair_vis), (rim, 1.0)] {
                        let nl = n.dot(l.dir);
                        let diffuse = kk(tg, l.dir, 1.0) * (0.35 + 0.65 * smoothstep(-0.4, 0.6, nl));
                        let hv = (l.dir + v).normalize_or_zero();
                        let t1 = (tg + 0.10 * n).normalize();
                        let t2 = (tg - 0.15 * n).normalize();
                        let r_lobe = 0.16 * kk(t1, hv, 140.0);
                        let trt_lobe = 0.3 * kk(t2, hv, 28.0);
                        let spec_mask = smoothstep(-0.2, 0.4, nl);
                        let spec = spec_mask * (Vec3::splat(r_lobe) + trt_lobe * (alb * 2.0).min(Vec3::ONE));
                        c += l.color * lit * (alb * diffuse + spec);
                    }
                    c += ambient * alb * occ;
                }
                Material::Skin => {
                    for (l, lit) in [(key, vis), (fill, 0.5 + 0.5 * vis), (rim, 1.0)] {
                        let nl = n.dot(l.dir);
                        let wrap = ((nl + 0.35) / 1.35).max(0.0);
                        let hv = (l.dir + v).normalize_or_zero();
                        let spec = 0.05 * n.dot(hv).max(0.0).powf(40.0) * (nl > 0.0) as u8 as f32;
                        // A touch of red in the terminator, as light scatters under skin.
                        let sss = Vec3::new(0.12, 0.03, 0.02) * smoothstep(-0.3, 0.2, nl) * (1.0 - nl.abs());
                        c += l.color * lit * (albedo * wrap + Vec3::splat(spec) + sss * albedo);
                    }
                    c += ambient * albedo * occ;
                }
                _ => {
                    for (l, lit) in [(key, vis), (fill, 1.0)] {
                        c += l.color * lit * albedo * n.dot(l.dir).max(0.0);
                    }
                    c += ambient * albedo * occ;
                }
            }
            let c = c * (0.55 + 0.45 * occ) * PREVIEW_EXPOSURE;
            let tone = |x: f32| linear_to_srgb(1.0 - (-1.25 * x).exp());
            [tone(c.x), tone(c.y), tone(c.z)]
        })
        .collect();
    Ok(Image { width: w, height: h, data }.downsample(ss))
}

/// Screen-space ambient occlusion from the interpolated linear depth (channel `C − 1`):
/// the fraction of nearby samples noticeably in front of a pixel, within a range so that
/// distant foreground does not darken the background surface. 1 = open.
fn ambient_occlusion(
    frame: &Frame,
    px: &[f32],
    channels: usize,
    samples: usize,
    scene_radius: f32,
    ss: usize,
) -> Vec<f32> {
    let (w, h) = (frame.raster.width, frame.raster.height);
    let depth = |i: usize| if frame.raster.tri[i] != 0 { px[i * channels + channels - 1] } else { f32::INFINITY };
    let reach = (0.018 * w as f32).max(2.0 * ss as f32);
    let (eps, range) = (0.004 * scene_radius, 0.25 * scene_radius);
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            if frame.raster.tri[i] == 0 {
                return 1.0;
            }
            let d = depth(i);
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let mut occ = 0.0;
            for k in 0..samples {
                // A golden-angle spiral, rotated per pixel to trade banding for fine noise.
                let rot = ((i as u32).wrapping_mul(2_654_435_761) >> 24) as f32 / 256.0 * std::f32::consts::TAU;
                let a = k as f32 * 2.399_963 + rot;
                let r = reach * ((k as f32 + 0.5) / samples as f32).sqrt();
                let (sx, sy) = ((x + r * a.cos()).round(), (y + r * a.sin()).round());
                if sx < 0.0 || sy < 0.0 || sx >= w as f32 || sy >= h as f32 {
                    continue;
                }
                let dn = depth(sy as usize * w + sx as usize);
                let diff = d - dn;
                if diff > eps && diff < range {
                    occ += 1.0 - diff / range;
                }
            }
            1.0 - 0.8 * occ / samples as f32
        })
        .collect()
}

/// NDC → world ray helper used by tests: the world point on `camera`'s near plane under the
/// centre of pixel (`col`, `row`) of a `w × h` image, and the ray direction.
pub fn pixel_ray(camera: &Camera, col: usize, row: usize, w: usize, h: usize) -> (Vec3, Vec3) {
    let mut cam = *camera;
    cam.aspect = w as f32 / h as f32;
    let inv = cam.view_proj().inverse();
    let (x, y) = pixel_ndc(col, row, w, h);
    let a = inv * Vec4::new(x, y, -1.0, 1.0);
    let b = inv * Vec4::new(x, y, 1.0, 1.0);
    let (a, b) = (a.truncate() / a.w, b.truncate() / b.w);
    (a, (b - a).normalize())
}
