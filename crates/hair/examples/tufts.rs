//! Diagnostics for stray tufts: `cargo run -p strandhead-hair --example tufts -- STYLE [GUIDES]`
//! prints the stand-off distribution and the strands that stand out from their neighbours.
use strandhead_hair::{grow_guides, metrics, GrowOptions, HairSpec};
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let style = args.get(1).and_then(|s| Style::from_name(s)).ok_or("usage: tufts STYLE [GUIDES]")?;
    let guides: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    let spec = HairSpec::for_style(style);
    let seed = std::env::var("SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let g = grow_guides(&head, &spec, &GrowOptions { guides, points: 100, seed })?;
    let uv: Vec<_> = g.roots.iter().map(|r| r.uv).collect();
    let pos: Vec<_> = g.roots.iter().map(|r| r.position).collect();
    let pairs = metrics::local_pairs(&pos, &metrics::delaunay_pairs(&uv));
    let so = metrics::standoff(&head, &g.strands);
    let mut sorted = so.clone();
    sorted.sort_unstable_by(f32::total_cmp);
    let q = |f: f32| sorted[((sorted.len() - 1) as f32 * f) as usize];
    println!(
        "standoff mm: p50 {:.1} p90 {:.1} p99 {:.1} max {:.1}",
        q(0.5) * 1e3,
        q(0.9) * 1e3,
        q(0.99) * 1e3,
        q(1.0) * 1e3
    );
    for margin in [0.004f32, 0.008, 0.015] {
        let s = metrics::stray_strands(&so, &pairs, margin);
        println!("margin {:.0} mm: {} stray", margin * 1e3, s.len());
        for &i in s.iter().take(8) {
            let r = g.roots[i].position;
            println!("   #{i} root ({:.3} {:.3} {:.3}) standoff {:.1} mm", r.x, r.y, r.z, so[i] * 1e3);
        }
    }
    if let Some(i) = std::env::var("DUMP").ok().and_then(|s| s.parse::<usize>().ok()) {
        use strandhead_hair::HeadSurface;
        for (j, p) in g.strands.strand(i).iter().enumerate().step_by(5) {
            println!("{j:3} ({:.4} {:.4} {:.4}) sdf {:.1} mm", p.x, p.y, p.z, head.head_sdf(*p).0 * 1e3);
        }
    }
    Ok(())
}
