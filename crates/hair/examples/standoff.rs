//! Clearance of every style from the head and the face volume, as the pipeline's collision
//! losses see it: `cargo run --release -p strandhead-hair --example standoff -- [GUIDES] [SEED]`.
//! Per style: the smallest head SDF over non-root points, the share of strands below 1.3 mm,
//! Σ relu(1 mm − sdf) (L_colli before its weight), Σ relu(2 mm − face SDF) (L_face), C_mean.
use strandhead_hair::{grow_guides, metrics, GrowOptions, HairSpec, HeadSurface};
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let guides: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(7);
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    println!("style             min_mm  <1.3mm  colli_sum  face_min_mm  face_sum  C_mean  C_target  root_max_mm");
    for style in Style::ALL {
        let only = std::env::var("STYLE").ok();
        if style == Style::Bald || only.is_some_and(|o| !o.split(',').any(|n| n == style.name())) {
            continue;
        }
        let spec = HairSpec::for_style(style);
        let g = grow_guides(&head, &spec, &GrowOptions { guides, points: 100, seed })?;
        let cl = metrics::clearance(&head, &g.strands);
        let fc = metrics::face_clearance(&head, &g.strands);
        let colli: f32 =
            g.strands.iter().flat_map(|s| s.iter().skip(1)).map(|p| (0.001 - head.head_sdf(*p).0).max(0.0)).sum();
        let face: f32 = if spec.fringe {
            0.0
        } else {
            g.strands.iter().flat_map(|s| s.iter().skip(1)).map(|p| (0.002 - head.face_sdf(*p).0).max(0.0)).sum()
        };
        let below = cl.iter().filter(|c| **c < 0.0013).count();
        let root_max = (0..g.strands.num_strands())
            .filter_map(|i| g.strands.root(i))
            .map(|r| head.scalp_distance(r))
            .fold(0.0f32, f32::max);
        println!(
            "{:<16} {:7.3} {:7} {:10.4} {:12.3} {:9.4} {:7.4} {:9.3} {:12.3}",
            style.name(),
            cl.iter().copied().fold(f32::INFINITY, f32::min) * 1e3,
            below,
            colli,
            fc.iter().copied().fold(f32::INFINITY, f32::min) * 1e3,
            face,
            strandhead_geom::c_mean(&g.strands),
            spec.c_target,
            root_max * 1e3
        );
    }
    Ok(())
}
