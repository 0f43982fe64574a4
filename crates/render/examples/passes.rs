//! Writes every pass of the stand-in head with a synthetic groom, and of a view whose
//! camera sits inside the groom (triangles crossing the near plane are clipped), as PNGs:
//! `cargo run --release -p strandhead-render --example passes -- OUT_DIR [SIZE]`.

use glam::Vec3;
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_render::camera::Camera;
use strandhead_render::passes::{render_pass, Pass};
use strandhead_render::scene::{Material, Scene};
use strandhead_render::{shapes, Topology};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: passes OUT_DIR [SIZE]")?);
    let size: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(384);
    std::fs::create_dir_all(&out)?;
    let head = shapes::standin_head();
    let (lo, hi) = head.bounds().ok_or("empty head")?;
    let (c, r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let groom = shapes::groom_on_ellipsoid(c, r, 1500, 40, 1);
    let mesh = prism::prismatize(&groom, Radius::Uniform(0.0012), &PrismConfig { sides: 4, center: c })?;
    let mut scene = Scene::new();
    scene.add_mesh("head", Material::Skin, &head, Vec3::new(0.8, 0.55, 0.45));
    scene.add_strands("hair", &mesh, groom.points(), &[Vec3::new(0.09, 0.05, 0.03)]);
    let topo = Topology::new(&scene.faces);
    let side = Camera::look_at(c + Vec3::new(0.45, 0.05, 0.35), c - Vec3::new(0.0, 0.04, 0.0), 35.0, 0.1, 5.0);
    // Eye 4 cm behind the head surface's back, near plane 2 cm: the closest strands cross it.
    let inside = Camera::look_at(c + Vec3::new(0.03, 0.0, -0.13), c + Vec3::new(0.0, -0.05, 0.0), 70.0, 0.02, 5.0);
    for (name, cam) in [("side", side), ("near_clip", inside)] {
        for (pass, label) in
            [(Pass::Normal, "normal"), (Pass::Depth, "depth"), (Pass::Mask, "mask"), (Pass::Shaded, "shaded")]
        {
            let img = render_pass(&scene, &topo, &cam, pass, size)?;
            let path = out.join(format!("{name}_{label}.png"));
            img.save_png(&path)?;
            println!("{}", path.display());
        }
    }
    Ok(())
}
