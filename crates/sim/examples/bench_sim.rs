//! Times the solver on 3000 guides × 100 points grown on the real head, 24 fps, 4 substeps,
//! gravity and a head shake; prints one JSON line (ms per frame, median of the frames).
//! `cargo run --release -p strandhead-sim --example bench_sim [guides] [frames] [iterations] [simd 0|1]`
use strandhead_hair::{grow_guides, GrowOptions};
use strandhead_head::{Assets, Head};
use strandhead_sim::{HeadMotion, SimParams, Simulator};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let guides: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(3000);
    let frames: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(24);
    let defaults = SimParams::default();
    let iterations: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(defaults.iterations);
    let simd = args.get(4).is_none_or(|a| a != "0");
    let params = SimParams { iterations, ..defaults };
    let assets = Assets::locate_or_fetch(None).expect("head assets");
    let head = Head::build(&Default::default(), &assets).expect("head");
    let spec = strandhead_spec::parse_prompt("long wavy hair").unwrap();
    let g = grow_guides(&head, &spec.hair, &GrowOptions { guides, points: 100, seed: 0 }).unwrap().strands;
    let lm = &head.landmarks;
    let pivot = 0.5 * (lm.ear_left + lm.ear_right) - glam::Vec3::Y * 0.02;
    let t = std::time::Instant::now();
    let mut sim = Simulator::new(&g, &head.sdf, HeadMotion::shake(pivot), params.clone()).unwrap();
    sim.set_simd(simd);
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let cpu0 = process_cpu_s();
    let wall0 = std::time::Instant::now();
    let mut ms: Vec<f64> = (0..frames)
        .map(|_| {
            let t = std::time::Instant::now();
            sim.step_frame();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let wall_ms = wall0.elapsed().as_secs_f64() * 1e3 / frames as f64;
    let cpu_ms = cpu0.zip(process_cpu_s()).map(|(a, b)| (b - a) * 1e3 / frames as f64);
    ms.sort_by(f64::total_cmp);
    // FNV-1a over the bits of the final positions: a change of any result shows here.
    let checksum = sim
        .positions()
        .iter()
        .flat_map(|p| p.to_array())
        .fold(0xcbf29ce484222325u64, |h, c| (h ^ c.to_bits() as u64).wrapping_mul(0x100000001b3));
    println!(
        "{{\"guides\":{guides},\"simd\":{simd},\"points\":{},\"substeps\":{},\"iterations\":{},\"fps\":{},\"setup_ms\":{setup_ms:.1},\"median_ms_per_frame\":{:.2},\"max_ms_per_frame\":{:.2},\"mean_ms_per_frame\":{wall_ms:.2},\"cpu_ms_per_frame\":{},\"threads\":{},\"checksum\":\"{checksum:016x}\"}}",
        g.num_points(),
        params.substeps,
        params.iterations,
        params.fps,
        ms[ms.len() / 2],
        ms[ms.len() - 1],
        cpu_ms.map_or("null".to_string(), |c| format!("{c:.1}")),
        rayon::current_num_threads()
    );
}

/// User + system CPU time of this process so far (all threads), from /proc (Linux);
/// `None` elsewhere. The CPU time per frame is what a frame costs independent of how
/// busy a shared machine is: on an idle machine with T threads, wall ≈ CPU / T.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may contain spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // Linux reports these in clock ticks of USER_HZ, 100 on every mainstream platform.
    Some((utime + stime) / 100.0)
}
