//! Preview images until the renderer lands: orthographic front / side / back views of the
//! strands over the shaded head, drawn with a depth buffer at 2× supersampling (so lines
//! come out anti-aliased), coloured by the hair colour with Kajiya–Kay tangent shading
//! (the flow of the hair is visible in the highlights) and darkened near the scalp (a
//! cheap stand-in for self-shadowing), plus a labelled contact sheet of many grooms.

use crate::surface::HeadSurface;
use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};
use strandhead_geom::{StrandSet, TriMesh};

/// Which way a view looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From the front (+z), the avatar's left on the image right.
    Front,
    /// From the avatar's right side (−x), the face on the image right.
    Side,
    /// From behind (−z).
    Back,
}

impl View {
    /// (image right, toward the viewer) in world space; up is +y.
    fn axes(self) -> (Vec3, Vec3) {
        match self {
            View::Front => (Vec3::X, Vec3::Z),
            View::Side => (Vec3::Z, Vec3::NEG_X),
            View::Back => (Vec3::NEG_X, Vec3::NEG_Z),
        }
    }
}

/// What to draw.
pub struct Scene<'a> {
    pub head: &'a TriMesh,
    pub skin_srgb: [f32; 3],
    pub hair: &'a StrandSet,
    pub hair_srgb: [f32; 3],
    /// The head's SDF, for darkening hair near the scalp.
    pub surface: &'a dyn HeadSurface,
}

fn to_lin(c: f32) -> f32 {
    strandhead_spec::hair_words::srgb_to_linear(c)
}
fn to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// World-space box the views frame: the head from the crown to a little below the chin,
/// widened to the hair.
fn frame(scene: &Scene) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = scene.head.bounds().unwrap_or((Vec3::splat(-0.1), Vec3::splat(0.1)));
    let lm = scene.surface.landmarks();
    lo.y = lo.y.max(lm.chin.y - 0.12);
    if let Some((hlo, hhi)) = scene.hair.bounds() {
        lo = lo.min(hlo);
        hi = hi.max(hhi);
    }
    lo.y = lo.y.max(lm.chin.y - 0.42);
    (lo - Vec3::splat(0.01), hi + Vec3::splat(0.01))
}

/// Renders one view, `w` × `h` pixels, framing `(lo, hi)`.
fn render_view(scene: &Scene, view: View, w: u32, h: u32, (lo, hi): (Vec3, Vec3)) -> RgbImage {
    const SS: u32 = 2;
    let (sw, sh) = (w * SS, h * SS);
    let (right, toward) = view.axes();
    let corners = [lo, hi, Vec3::new(lo.x, lo.y, hi.z), Vec3::new(hi.x, lo.y, lo.z)];
    let xs: Vec<f32> = corners.iter().map(|c| c.dot(right)).collect();
    let (xmin, xmax) = xs.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let span_x = xmax - xmin;
    let span_y = hi.y - lo.y;
    let scale = (sw as f32 / span_x).min(sh as f32 / span_y);
    let cx = 0.5 * (xmin + xmax);
    let cy = 0.5 * (lo.y + hi.y);
    let project = |p: Vec3| -> (Vec2, f32) {
        let x = (p.dot(right) - cx) * scale + sw as f32 * 0.5;
        let y = (cy - p.y) * scale + sh as f32 * 0.5;
        (Vec2::new(x, y), p.dot(toward))
    };
    let bg = [0.93f32, 0.93, 0.92].map(to_lin);
    let mut color = vec![bg; (sw * sh) as usize];
    let mut depth = vec![f32::NEG_INFINITY; (sw * sh) as usize];
    // Light from the viewer's upper left, in world space.
    let light = (toward * 0.8 + Vec3::Y * 0.5 - right * 0.35).normalize();

    // Head: smooth-shaded triangles.
    let normals = scene.head.vertex_normals();
    let skin = scene.skin_srgb.map(to_lin);
    let scalp_shadow = scalp_shadow(scene);
    for f in &scene.head.faces {
        let idx = f.map(|i| i as usize);
        let pv = idx.map(|i| project(scene.head.positions[i]));
        let (a, b, c) = (pv[0].0, pv[1].0, pv[2].0);
        let area = (b - a).perp_dot(c - a);
        if area.abs() < 1e-9 {
            continue;
        }
        let minx = a.x.min(b.x).min(c.x).floor().max(0.0) as i32;
        let maxx = a.x.max(b.x).max(c.x).ceil().min(sw as f32 - 1.0) as i32;
        let miny = a.y.min(b.y).min(c.y).floor().max(0.0) as i32;
        let maxy = a.y.max(b.y).max(c.y).ceil().min(sh as f32 - 1.0) as i32;
        for y in miny..=maxy {
            for x in minx..=maxx {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (b - p).perp_dot(c - p) / area;
                let w1 = (c - p).perp_dot(a - p) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * pv[0].1 + w1 * pv[1].1 + w2 * pv[2].1;
                let k = (y as u32 * sw + x as u32) as usize;
                if z > depth[k] {
                    depth[k] = z;
                    let n = (normals[idx[0]] * w0 + normals[idx[1]] * w1 + normals[idx[2]] * w2).normalize_or_zero();
                    let lambert = n.dot(light).max(0.0);
                    let rim = 0.25 + 0.75 * n.dot(toward).max(0.0);
                    let s = 0.18 + 0.82 * lambert * rim;
                    let shadow = w0 * scalp_shadow[idx[0]] + w1 * scalp_shadow[idx[1]] + w2 * scalp_shadow[idx[2]];
                    color[k] = skin.map(|c| c * s * (1.0 - shadow));
                }
            }
        }
    }

    // Hair: depth-tested lines, Kajiya–Kay shading.
    let hair = scene.hair_srgb.map(to_lin);
    let half = (light + toward).normalize();
    let thickness = (SS as f32 * 0.55).max(1.0);
    for strand in scene.hair.iter() {
        let n = strand.len();
        for j in 0..n.saturating_sub(1) {
            let (p0, p1) = (strand[j], strand[j + 1]);
            let t = (p1 - p0).normalize_or_zero();
            let tl = t.dot(light);
            let th = t.dot(half);
            let diffuse = (1.0 - tl * tl).max(0.0).sqrt();
            let spec = (1.0 - th * th).max(0.0).sqrt().powf(60.0);
            let sdf = scene.surface.head_sdf(p0).0;
            let occl = 0.35 + 0.65 * ((sdf - 0.001) / 0.012).clamp(0.0, 1.0);
            let tip = 1.0 - 0.15 * (j as f32 / n as f32);
            let shade = (0.12 + 0.88 * diffuse) * occl * tip;
            // Primary highlight white, secondary (transmitted) tinted by the hair.
            let c = hair.map(|h| h * shade + (0.06 + 0.5 * h) * spec * occl);
            let (a, za) = project(p0);
            let (b, zb) = project(p1);
            let len = a.distance(b);
            let steps = (len / 0.5).ceil().max(1.0) as usize;
            for s in 0..=steps {
                let f = s as f32 / steps as f32;
                let q = a.lerp(b, f);
                let z = za + (zb - za) * f + 0.0008;
                let r = thickness * 0.5;
                let (x0, x1) = ((q.x - r).round() as i32, (q.x + r).round() as i32 - 1);
                let (y0, y1) = ((q.y - r).round() as i32, (q.y + r).round() as i32 - 1);
                for y in y0.max(0)..=y1.min(sh as i32 - 1) {
                    for x in x0.max(0)..=x1.min(sw as i32 - 1) {
                        let k = (y as u32 * sw + x as u32) as usize;
                        if z > depth[k] {
                            depth[k] = z;
                            color[k] = c;
                        }
                    }
                }
            }
        }
    }

    // Downsample.
    let mut img = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0f32; 3];
            for dy in 0..SS {
                for dx in 0..SS {
                    let c = color[((y * SS + dy) * sw + x * SS + dx) as usize];
                    for i in 0..3 {
                        acc[i] += c[i];
                    }
                }
            }
            let n = (SS * SS) as f32;
            img.put_pixel(x, y, Rgb(acc.map(|a| (to_srgb(a / n) * 255.0 + 0.5) as u8)));
        }
    }
    img
}

/// Cell size of the hair-point count behind [`scalp_shadow`] (metres).
const SHADOW_CELL: f32 = 0.004;
/// Hair points in a vertex's cell at which the scalp is fully shaded.
const SHADOW_FULL: f32 = 60.0;

/// How much hair shades each head vertex (0 none .. 0.7): the count of hair points in the
/// 4 mm cells at the vertex and 4 mm out along its normal. Scalp showing between strands
/// is in the hair's shadow; lit at full strength it read as speckles through short hair,
/// where a preview's few thousand strands cannot cover the skin.
fn scalp_shadow(scene: &Scene) -> Vec<f32> {
    let key = |p: Vec3| (p / SHADOW_CELL).floor().as_ivec3().to_array();
    let mut count: std::collections::HashMap<[i32; 3], u32> = std::collections::HashMap::new();
    for strand in scene.hair.iter() {
        for p in strand {
            *count.entry(key(*p)).or_default() += 1;
        }
    }
    let normals = scene.head.vertex_normals();
    scene
        .head
        .positions
        .iter()
        .zip(&normals)
        .map(|(p, n)| {
            let c = [0.0, 0.5, 1.0].iter().map(|&f| count.get(&key(*p + *n * (f * SHADOW_CELL))).copied().unwrap_or(0));
            0.7 * (c.sum::<u32>() as f32 / SHADOW_FULL).min(1.0)
        })
        .collect()
}

/// Front, side and back views side by side, each `w` × `h`.
pub fn render_views(scene: &Scene, w: u32, h: u32) -> RgbImage {
    let fr = frame(scene);
    let views = [View::Front, View::Side, View::Back];
    let mut out = RgbImage::new(w * views.len() as u32, h);
    for (i, v) in views.iter().enumerate() {
        let img = render_view(scene, *v, w, h, fr);
        image::imageops::replace(&mut out, &img, (i as u32 * w) as i64, 0);
    }
    out
}

/// Tiles labelled images into a sheet with `columns` columns.
pub fn contact_sheet(cells: &[(String, RgbImage)], columns: usize) -> RgbImage {
    let columns = columns.max(1);
    let (cw, ch) = cells.first().map(|(_, i)| (i.width(), i.height())).unwrap_or((1, 1));
    let label_h = 14u32;
    let rows = cells.len().div_ceil(columns) as u32;
    let mut out = RgbImage::from_pixel(cw * columns as u32, rows * (ch + label_h), Rgb([255, 255, 255]));
    for (k, (label, img)) in cells.iter().enumerate() {
        let (col, row) = ((k % columns) as u32, (k / columns) as u32);
        let (x0, y0) = (col * cw, row * (ch + label_h));
        draw_text(&mut out, x0 + 4, y0 + 3, label, Rgb([30, 30, 30]));
        image::imageops::replace(&mut out, img, x0 as i64, (y0 + label_h) as i64);
    }
    out
}

/// A 5×7 pixel font for labels: upper-case letters, digits, `_ - . /` and space.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [30, 17, 17, 17, 17, 17, 30],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 10, 4, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        '/' => [1, 1, 2, 4, 8, 16, 16],
        _ => [0; 7],
    }
}

/// Draws `text` with its top-left at (x, y).
pub fn draw_text(img: &mut RgbImage, x: u32, y: u32, text: &str, color: Rgb<u8>) {
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5u32 {
                if bits & (16 >> col) != 0 {
                    let (px, py) = (x + k as u32 * 6 + col, y + row as u32);
                    if px < img.width() && py < img.height() {
                        img.put_pixel(px, py, color);
                    }
                }
            }
        }
    }
}
