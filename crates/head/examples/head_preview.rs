//! Builds a head for a prompt and writes orthographic preview PNGs (front, side, back,
//! top) coloured by region, with timings on stderr:
//!
//! `cargo run --release -p strandhead-head --example head_preview -- "a man" /tmp/preview`

use glam::{Vec2, Vec3};
use std::time::Instant;
use strandhead_head::{Assets, Head, Region};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let prompt = args.get(1).cloned().unwrap_or_else(|| "a man".into());
    let out = std::path::PathBuf::from(args.get(2).cloned().unwrap_or_else(|| "/tmp/head_preview".into()));
    std::fs::create_dir_all(&out)?;
    let assets = Assets::locate_or_fetch(None)?;
    let spec = strandhead_spec::parse_prompt(&prompt)?.head;
    let t = Instant::now();
    let head = Head::build(&spec, &assets)?;
    eprintln!("first build {:.3} s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let head2 = Head::build(&spec, &assets)?;
    eprintln!("cached build {:.3} s", t.elapsed().as_secs_f64());
    assert_eq!(head.mesh, head2.mesh);
    for (name, m) in [("head", &head.mesh), ("face volume", &head.face_volume)] {
        let t = Instant::now();
        let _ = strandhead_head::SdfGrid::from_mesh(m, 128, 0.05);
        eprintln!("{name} sdf grid {:.3} s ({} tris)", t.elapsed().as_secs_f64(), m.faces.len());
    }
    let (lo, hi) = head.bounds();
    eprintln!(
        "verts {} tris {} scalp tris {} area {:.4} m2 bbox {lo} {hi} crown-chin {:.3}",
        head.mesh.positions.len(),
        head.mesh.faces.len(),
        head.scalp.mesh.faces.len(),
        head.scalp.area,
        head.landmarks.head_height()
    );
    for (name, dir, up) in [
        ("front", Vec3::Z, Vec3::Y),
        ("side", Vec3::X, Vec3::Y),
        ("back", -Vec3::Z, Vec3::Y),
        ("top", Vec3::Y, -Vec3::Z),
        ("right", -Vec3::X, Vec3::Y),
    ] {
        render(&head, dir, up, &out.join(format!("{name}.png")))?;
    }
    render_uv(&head, &out.join("uv.png"))?;
    Ok(())
}

/// Orthographic view from `dir` (pointing at the viewer), shaded by normal, tinted by region.
fn render(head: &Head, dir: Vec3, up: Vec3, path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let size = 400u32;
    let right = up.cross(dir);
    let c = head.center();
    let scale = 0.36 / size as f32; // metres per pixel
    let mut depth = vec![f32::NEG_INFINITY; (size * size) as usize];
    let mut img = image::RgbImage::new(size, size);
    let project = |p: Vec3| {
        let d = p - c;
        (Vec2::new(d.dot(right) / scale + size as f32 / 2.0, size as f32 / 2.0 - d.dot(up) / scale), d.dot(dir))
    };
    let mut draw = |a: Vec3, b: Vec3, cc: Vec3, col: [f32; 3]| {
        let n = (b - a).cross(cc - a).normalize_or_zero();
        let shade = n.dot(dir).max(0.0) * 0.8 + 0.2;
        let (pa, za) = project(a);
        let (pb, zb) = project(b);
        let (pc, zc) = project(cc);
        let lo = pa.min(pb).min(pc).floor().max(Vec2::ZERO);
        let hi = pa.max(pb).max(pc).ceil().min(Vec2::splat(size as f32 - 1.0));
        let area = (pb - pa).perp_dot(pc - pa);
        if area.abs() < 1e-9 {
            return;
        }
        for y in lo.y as u32..=hi.y as u32 {
            for x in lo.x as u32..=hi.x as u32 {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let l1 = (q - pa).perp_dot(pc - pa) / area;
                let l2 = (pb - pa).perp_dot(q - pa) / area;
                let l0 = 1.0 - l1 - l2;
                if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                    continue;
                }
                let z = l0 * za + l1 * zb + l2 * zc;
                let k = (x + size * y) as usize;
                if z > depth[k] {
                    depth[k] = z;
                    img.put_pixel(x, y, image::Rgb(col.map(|v| (v * shade * 255.0).clamp(0.0, 255.0) as u8)));
                }
            }
        }
    };
    for f in &head.mesh.faces {
        let r = f.map(|v| head.regions[v as usize]);
        let col = if r.iter().all(|&x| x == Region::Scalp) {
            [0.3, 0.5, 1.0]
        } else if r.iter().all(|&x| x == Region::Face) {
            [1.0, 0.8, 0.3]
        } else if r.contains(&Region::Ear) {
            [0.9, 0.3, 0.3]
        } else if r.iter().all(|&x| x == Region::Neck) {
            [0.6, 0.6, 0.6]
        } else {
            head.skin_srgb
        };
        let [a, b, cc] = f.map(|v| head.mesh.positions[v as usize]);
        draw(a, b, cc, col);
    }
    for e in &head.eyes {
        for f in &e.faces {
            let [a, b, cc] = f.map(|v| e.positions[v as usize]);
            draw(a, b, cc, [1.0, 1.0, 1.0]);
        }
    }
    img.save(path)?;
    Ok(())
}

/// The scalp chart: triangles in uv, coloured by 3D height; flipped ones red.
fn render_uv(head: &Head, path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let size = 400u32;
    let mut img = image::RgbImage::new(size, size);
    let s = &head.scalp;
    let (ylo, yhi) =
        s.mesh.positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |a, p| (a.0.min(p.y), a.1.max(p.y)));
    for (t, f) in s.mesh.faces.iter().enumerate() {
        let q = f.map(|v| s.uv[v as usize] * size as f32);
        let q = q.map(|p| Vec2::new(p.x, size as f32 - p.y));
        let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        let h = (f.iter().map(|&v| s.mesh.positions[v as usize].y).sum::<f32>() / 3.0 - ylo) / (yhi - ylo);
        let flipped = s.uv_signed_areas()[t] >= 0.0;
        let col = if flipped { [255, 0, 0] } else { [(h * 200.0) as u8 + 40, 120, ((1.0 - h) * 200.0) as u8 + 40] };
        let lo = q[0].min(q[1]).min(q[2]).floor().max(Vec2::ZERO);
        let hi = q[0].max(q[1]).max(q[2]).ceil().min(Vec2::splat(size as f32 - 1.0));
        for y in lo.y as u32..=hi.y as u32 {
            for x in lo.x as u32..=hi.x as u32 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let l1 = (p - q[0]).perp_dot(q[2] - q[0]) / area;
                let l2 = (q[1] - q[0]).perp_dot(p - q[0]) / area;
                if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
                    let edge = l1.min(l2).min(1.0 - l1 - l2) < 0.08;
                    img.put_pixel(x, y, image::Rgb(if edge { [20, 20, 20] } else { col }));
                }
            }
        }
    }
    img.save(path)?;
    Ok(())
}
