//! Times the solver on 3000 guides × 100 points grown on the real head, 24 fps, 4 substeps,
//! gravity and a head shake; prints one JSON line (ms per frame, median of the frames).
//! `cargo run --release -p strandhead-sim --example bench_sim [guides] [frames]`
use strandhead_hair::{grow_guides, GrowOptions};
use strandhead_head::{Assets, Head};
use strandhead_sim::{HeadMotion, SimParams, Simulator};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let guides: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(3000);
    let frames: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(24);
    let assets = Assets::locate_or_fetch(None).expect("head assets");
    let head = Head::build(&Default::default(), &assets).expect("head");
    let spec = strandhead_spec::parse_prompt("long wavy hair").unwrap();
    let g = grow_guides(&head, &spec.hair, &GrowOptions { guides, points: 100, seed: 0 }).unwrap().strands;
    let lm = &head.landmarks;
    let pivot = 0.5 * (lm.ear_left + lm.ear_right) - glam::Vec3::Y * 0.02;
    let t = std::time::Instant::now();
    let mut sim = Simulator::new(&g, &head.sdf, HeadMotion::shake(pivot), SimParams::default()).unwrap();
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut ms: Vec<f64> = (0..frames)
        .map(|_| {
            let t = std::time::Instant::now();
            sim.step_frame();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "{{\"guides\":{guides},\"points\":{},\"substeps\":4,\"fps\":24,\"setup_ms\":{setup_ms:.1},\"median_ms_per_frame\":{:.2},\"max_ms_per_frame\":{:.2},\"threads\":{}}}",
        g.num_points(),
        ms[ms.len() / 2],
        ms[ms.len() - 1],
        rayon::current_num_threads()
    );
}
