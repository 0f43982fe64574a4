//! Prints where along the strands the curvature sits (mean c per tenth of the strand):
//! `cargo run -p strandhead-hair --example curvature_profile -- STYLE`.
use strandhead_hair::{grow_guides, GrowOptions, HairSpec};
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    for name in std::env::args().skip(1) {
        let style = Style::from_name(&name).ok_or("unknown style")?;
        let spec = HairSpec::for_style(style);
        let g = grow_guides(&head, &spec, &GrowOptions { guides: 800, points: 100, seed: 1 })?;
        let mut bins = [0.0f64; 10];
        let mut max_c = 0.0f32;
        for s in g.strands.iter() {
            for (j, c) in strandhead_geom::curvatures(s).iter().enumerate() {
                bins[(j * 10 / 98).min(9)] += *c as f64;
                max_c = max_c.max(*c);
            }
        }
        let n = g.strands.num_strands() as f64 * 9.8;
        let b: Vec<String> = bins.iter().map(|v| format!("{:.3}", v / n)).collect();
        println!("{name:14} {} max {max_c:.3}", b.join(" "));
        if std::env::var("DEBUG_STRAND").is_ok() {
            let s = g.strands.strand(5);
            let c = strandhead_geom::curvatures(s);
            for (j, p) in s.iter().enumerate().step_by(3) {
                println!(
                    "  {j:3} {:.4} {:.4} {:.4}  c {:.3}",
                    p.x,
                    p.y,
                    p.z,
                    c.get(j.saturating_sub(1)).copied().unwrap_or(0.0)
                );
            }
        }
    }
    Ok(())
}
// (debug helper below is used with DEBUG_STRAND=1)
