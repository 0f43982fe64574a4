//! Writes what the diffusion models see: the normal and depth passes of the stand-in head with
//! a synthetic groom from four sampled HumanNorm cameras, as one contact sheet
//! (`cargo run --profile test -p strandhead-guide --example sds_views -- OUT.png`).

use glam::Vec3;
use strandhead_guide::guidance::{Guidance, GuidanceOutput, GuidanceRequest};
use strandhead_guide::{GuideError, HairGeometrySds, HairSdsOptions};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};
use strandhead_render::Image;

/// Never asked: the example only renders.
struct NoLoss;
impl Guidance for NoLoss {
    fn guide(&mut self, req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError> {
        Ok(GuidanceOutput { loss: 0.0, grad: vec![0.0; req.images.data.len()], timestep: 0 })
    }
    fn preferred_size(&self) -> usize {
        256
    }
    fn name(&self) -> String {
        "none".into()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "sds_views.png".into());
    let head = standin_head();
    let guides = groom_on_ellipsoid(Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098), 1500, 100, 2);
    let mut sds = HairGeometrySds::new(Box::new(NoLoss), "", &head, HairSdsOptions::for_scalp_area(0.035))?;
    let mut tiles = Vec::new();
    for step in 0..4 {
        let view = sds.view_of_step(step);
        let p = sds.render(&guides, &view)?;
        println!(
            "step {step}: azimuth {:.0}°, elevation {:.0}°, {:?}",
            view.azimuth_deg, view.elevation_deg, view.view
        );
        tiles.push(Image::from_channels(p.size, p.size, 3, &p.normal.data));
        tiles.push(Image::from_channels(p.size, p.size, 3, &p.depth.data));
    }
    Image::grid(&tiles, 4)?.save_png(std::path::Path::new(&out))?;
    println!("wrote {out}");
    Ok(())
}
