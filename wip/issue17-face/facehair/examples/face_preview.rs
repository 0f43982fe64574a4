//! Renders a head with its skin texture, eyes and face hair (orthographic, front and
//! three-quarter views of the face, Lambert-shaded) to look at what the face crates make:
//!
//! `cargo run --release -p strandhead-facehair --example face_preview -- "a man with a goatee" out/face.png`
//!
//! Several prompts separated by `|` make one row each (a contact sheet); `SCALP=1` adds the
//! scalp hair (procedural groom, 1500 guides → 6000 strands). With `--each PROMPTS.txt DIR`
//! it writes one front view per prompt line, with the scalp hair, as `DIR/NN.png` (what
//! `bench/face_detect.py` reads).

use glam::{Mat3, Vec2, Vec3};
use strandhead_head::{Assets, BuildOptions, Head, SkinTexture};

const SIZE: u32 = 360;

struct Canvas {
    img: image::RgbImage,
    depth: Vec<f32>,
}

struct View {
    rot: Mat3,
    center: Vec3,
    scale: f32,
}

impl View {
    fn project(&self, p: Vec3) -> (Vec2, f32) {
        let q = self.rot * (p - self.center);
        (Vec2::new(q.x / self.scale + SIZE as f32 / 2.0, SIZE as f32 / 2.0 - q.y / self.scale), q.z)
    }
}

fn light(n: Vec3, view: &View) -> f32 {
    let n = view.rot * n;
    let l = Vec3::new(-0.3, 0.4, 1.0).normalize();
    0.25 + 0.75 * n.dot(l).max(0.0)
}

impl Canvas {
    fn tri(&mut self, view: &View, p: [Vec3; 3], col: &dyn Fn(Vec3) -> Vec3) {
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        if (view.rot * n).z <= 0.0 {
            return;
        }
        let shade = light(n, view);
        let q = p.map(|x| view.project(x));
        let area = (q[1].0 - q[0].0).perp_dot(q[2].0 - q[0].0);
        if area.abs() < 1e-9 {
            return;
        }
        let lo = q[0].0.min(q[1].0).min(q[2].0).floor().max(Vec2::ZERO);
        let hi = q[0].0.max(q[1].0).max(q[2].0).ceil().min(Vec2::splat(SIZE as f32 - 1.0));
        for y in lo.y as u32..=hi.y as u32 {
            for x in lo.x as u32..=hi.x as u32 {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let b1 = (c - q[0].0).perp_dot(q[2].0 - q[0].0) / area;
                let b2 = (q[1].0 - q[0].0).perp_dot(c - q[0].0) / area;
                let b0 = 1.0 - b1 - b2;
                if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                    continue;
                }
                let z = b0 * q[0].1 + b1 * q[1].1 + b2 * q[2].1;
                self.put(x, y, z, col(Vec3::new(b0, b1, b2)) * shade);
            }
        }
    }

    fn put(&mut self, x: u32, y: u32, z: f32, c: Vec3) {
        let k = (y * SIZE + x) as usize;
        if z > self.depth[k] {
            self.depth[k] = z;
            let px = c.to_array().map(|v| (v.clamp(0.0, 1.0) * 255.0) as u8);
            self.img.put_pixel(x, y, image::Rgb(px));
        }
    }

    fn line(&mut self, view: &View, a: Vec3, b: Vec3, c: Vec3) {
        let (pa, za) = view.project(a);
        let (pb, zb) = view.project(b);
        let n = ((pb - pa).length().ceil() as usize).max(1) * 2;
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let p = pa.lerp(pb, t);
            if p.x >= 0.0 && p.y >= 0.0 && p.x < SIZE as f32 && p.y < SIZE as f32 {
                self.put(p.x as u32, p.y as u32, za + (zb - za) * t + 1e-4, c);
            }
        }
    }
}

/// Strands with one colour each, drawn as lines.
type Lines = Vec<(strandhead_geom::StrandSet, Vec<[f32; 3]>)>;

fn draw(head: &Head, tex: &SkinTexture, groups: &Lines, canvas: &mut Canvas, view: &View) {
    let uv = head.uv.as_ref().unwrap();
    for (f, tri) in head.mesh.faces.iter().enumerate() {
        let p = tri.map(|v| head.mesh.positions[v as usize]);
        let q = uv.faces[f].map(|t| uv.uvs[t as usize]);
        canvas.tri(view, p, &|b| {
            let at = q[0] * b.x + q[1] * b.y + q[2] * b.z;
            Vec3::from_array(tex.sample(at))
        });
    }
    for (e, alb) in head.eyes.iter().zip(&head.eye_albedo) {
        for tri in &e.faces {
            let p = tri.map(|v| e.positions[v as usize]);
            let c = tri.map(|v| Vec3::from_array(alb[v as usize]));
            canvas.tri(view, p, &|b| c[0] * b.x + c[1] * b.y + c[2] * b.z);
        }
    }
    for (strands, colors) in groups {
        for (s, c) in strands.iter().zip(colors) {
            for w in s.windows(2) {
                canvas.line(view, w[0], w[1], Vec3::from_array(*c));
            }
        }
    }
}

/// The head, its texture and every hair group of a prompt, timed on stderr.
fn build(prompt: &str, assets: &Assets, scalp: bool) -> Result<(Head, SkinTexture, Lines), Box<dyn std::error::Error>> {
    let spec = strandhead_spec::parse_prompt(prompt.trim())?;
    let t = std::time::Instant::now();
    let head = Head::build_with(&spec.head, assets, &BuildOptions::with_sdf_resolution(64))?;
    let t_head = t.elapsed().as_secs_f64();
    let tex = head.skin_texture(assets, strandhead_head::skin::SKIN_TEXTURE_SIZE)?;
    let t_tex = t.elapsed().as_secs_f64() - t_head;
    let groups = strandhead_facehair::grow(&head, &spec.head.face, &spec.hair.color, 1);
    let t_hair = t.elapsed().as_secs_f64() - t_head - t_tex;
    eprintln!(
        "{prompt}: head {t_head:.2} s, texture {t_tex:.2} s, face hair {t_hair:.2} s; eyes {}; groups {:?}",
        head.eye_color,
        groups.iter().map(|g| (g.name.as_str(), g.strands.num_strands())).collect::<Vec<_>>()
    );
    let mut lines: Lines = groups.into_iter().map(|g| (g.strands, g.color_srgb)).collect();
    if scalp && !spec.hair.is_bald() {
        let opts = strandhead_hair::GrowOptions { guides: 1500, points: 40, seed: 1 };
        let guides = strandhead_hair::grow_guides(&head, &spec.hair, &opts)?;
        let dense = strandhead_hair::densify(&head, &guides, 6000, 2)?;
        let n = dense.strands.num_strands();
        lines.insert(0, (dense.strands, vec![spec.hair.color.srgb; n]));
    }
    Ok((head, tex, lines))
}

fn render(head: &Head, tex: &SkinTexture, lines: &Lines, az: f32) -> image::RgbImage {
    let l = head.landmarks;
    let center = Vec3::new(0.0, 0.5 * (l.eye_left.y + l.chin.y) + 0.01, l.eye_left.z);
    let mut canvas = Canvas {
        img: image::RgbImage::from_pixel(SIZE, SIZE, image::Rgb([235, 235, 232])),
        depth: vec![f32::NEG_INFINITY; (SIZE * SIZE) as usize],
    };
    let view = View { rot: Mat3::from_rotation_y(-az.to_radians()), center, scale: 0.24 / SIZE as f32 };
    draw(head, tex, lines, &mut canvas, &view);
    canvas.img
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let assets = Assets::locate_or_fetch(None)?;
    if args.get(1).map(String::as_str) == Some("--each") {
        let list = std::fs::read_to_string(args.get(2).ok_or("--each PROMPTS.txt DIR")?)?;
        let dir = std::path::PathBuf::from(args.get(3).ok_or("--each PROMPTS.txt DIR")?);
        std::fs::create_dir_all(&dir)?;
        for (i, prompt) in list.lines().filter(|l| !l.trim().is_empty()).enumerate() {
            let (head, tex, lines) = build(prompt, &assets, true)?;
            render(&head, &tex, &lines, 0.0).save(dir.join(format!("{:02}.png", i + 1)))?;
        }
        return Ok(());
    }
    let prompts: Vec<String> =
        args.get(1).cloned().unwrap_or_else(|| "a man".into()).split('|').map(str::to_string).collect();
    let out = std::path::PathBuf::from(args.get(2).cloned().unwrap_or_else(|| "out/face.png".into()));
    let scalp = std::env::var_os("SCALP").is_some();
    let views = [0f32, 35.0];
    let mut sheet = image::RgbImage::from_pixel(
        SIZE * views.len() as u32,
        SIZE * prompts.len() as u32,
        image::Rgb([235, 235, 232]),
    );
    for (row, prompt) in prompts.iter().enumerate() {
        let (head, tex, lines) = build(prompt, &assets, scalp)?;
        for (k, az) in views.iter().enumerate() {
            let img = render(&head, &tex, &lines, *az);
            for (x, y, px) in img.enumerate_pixels() {
                sheet.put_pixel(SIZE * k as u32 + x, SIZE * row as u32 + y, *px);
            }
        }
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    sheet.save(&out)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
