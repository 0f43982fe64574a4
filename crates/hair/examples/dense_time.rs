//! Times dense interpolation and prints a digest of the output (for determinism checks):
//! `cargo run --release -p strandhead-hair --example dense_time -- [STYLE] [DENSE] [REPEATS]`.
use strandhead_hair::{densify, grow_guides, GrowOptions, HairSpec};
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let style = args.get(1).and_then(|s| Style::from_name(s)).unwrap_or(Style::LongWavy);
    let count: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let repeats: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    let spec = HairSpec::for_style(style);
    let t = std::time::Instant::now();
    let guides = grow_guides(&head, &spec, &GrowOptions::default())?;
    println!("grow 3000 guides ({}): {:.2} s", style.name(), t.elapsed().as_secs_f32());
    for _ in 0..repeats {
        let t = std::time::Instant::now();
        let d = densify(&head, &guides, count, 1)?;
        let dt = t.elapsed().as_secs_f32();
        // FNV-1a over the point bytes: same seed ⇒ same digest.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for p in d.strands.points() {
            for b in p.to_array().iter().flat_map(|f| f.to_le_bytes()) {
                h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
            }
        }
        println!("dense {count}: {dt:.2} s, digest {h:016x}");
    }
    Ok(())
}
