//! Runs the full inverse-rendering protocol (see `tests/support/inverse.rs`) for prisms and
//! quad strips over several seeded perturbations and writes the convergence curves:
//!
//! `cargo run --release -p strandhead-render --example inverse_rendering -- [OUT_DIR] [SEEDS]`
//!
//! OUT_DIR defaults to the repository's `docs/` (writes `inverse_rendering.csv` and
//! `inverse_rendering.png`, each atomically); SEEDS defaults to 3. Environment overrides for
//! exploring the protocol: INV_STEPS, INV_LR (metres), INV_LEN (length weight), INV_STRANDS,
//! INV_VIEWS (use the first N views).

#[path = "../tests/support/inverse.rs"]
mod inverse;

use inverse::{optimise, Config, Kind, Record, Setup};
use strandhead_render::image::write_atomic;

fn env<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs"));
    let seeds: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(3);
    let mut cfg = Config::full();
    cfg.steps = env("INV_STEPS").unwrap_or(cfg.steps);
    cfg.lr = env("INV_LR").unwrap_or(cfg.lr);
    cfg.length_weight = env("INV_LEN").unwrap_or(cfg.length_weight);
    cfg.strands = env("INV_STRANDS").unwrap_or(cfg.strands);
    cfg.normal_weight = env("INV_NW").unwrap_or(cfg.normal_weight);
    cfg.mask_weight = env("INV_MW").unwrap_or(cfg.mask_weight);
    if let Some(n) = env::<usize>("INV_VIEWS") {
        cfg.views.truncate(n.max(1));
    }
    eprintln!("{cfg:?}");
    cfg.size = env("INV_SIZE").unwrap_or(cfg.size);
    cfg.smooth = env("INV_SMOOTH").unwrap_or(cfg.smooth);
    if let Some(b) = env::<usize>("INV_BLUR") {
        cfg.blur = (b, cfg.blur.1.min(b));
    }
    cfg.radius = env("INV_RADIUS").unwrap_or(cfg.radius);
    let diag: Option<usize> = env("INV_DIAG");
    let s = Setup::new(cfg);
    if let Some(blur_r) = diag {
        for kind in [Kind::Prism, Kind::QuadStrip] {
            inverse::diagnose(&s, kind, 1, blur_r);
        }
        return Ok(());
    }
    let mut curves: Vec<(Kind, Vec<Vec<Record>>)> = Vec::new();
    let kinds: Vec<Kind> = match std::env::var("INV_KINDS").as_deref() {
        Ok("prism") => vec![Kind::Prism],
        Ok("quad_strip") => vec![Kind::QuadStrip],
        _ => vec![Kind::Prism, Kind::QuadStrip],
    };
    for kind in kinds {
        let mut runs = Vec::new();
        for seed in 1..=seeds {
            let t = std::time::Instant::now();
            let c = optimise(&s, kind, seed);
            let (a, b) = (c[0], *c.last().unwrap());
            println!(
                "{:>10} seed {seed}: point error {:.3} -> {:.3} mm, image loss {:.5} -> {:.5} ({:.1} s)",
                kind.name(),
                a.error * 1e3,
                b.error * 1e3,
                a.loss,
                b.loss,
                t.elapsed().as_secs_f64()
            );
            runs.push(c);
        }
        let mean =
            |f: &dyn Fn(&Record) -> f64, i: usize| runs.iter().map(|r| f(&r[i])).sum::<f64>() / runs.len() as f64;
        let last = runs[0].len() - 1;
        println!(
            "{:>10} mean over {seeds} seeds: point error {:.3} -> {:.3} mm",
            kind.name(),
            mean(&|r| r.error, 0) * 1e3,
            mean(&|r| r.error, last) * 1e3
        );
        curves.push((kind, runs));
    }
    std::fs::create_dir_all(&out)?;
    let mut csv = String::from("kind,seed,step,image_loss,point_error_mm\n");
    for (kind, runs) in &curves {
        for (k, run) in runs.iter().enumerate() {
            for (i, r) in run.iter().enumerate() {
                csv += &format!("{},{},{i},{:.6},{:.4}\n", kind.name(), k + 1, r.loss, r.error * 1e3);
            }
        }
    }
    write_atomic(&out.join("inverse_rendering.csv"), csv.as_bytes())?;
    let png = plot(&curves)?;
    write_atomic(&out.join("inverse_rendering.png"), &png)?;
    println!("wrote {}", out.join("inverse_rendering.{csv,png}").display());
    Ok(())
}

/// Two panels side by side: left the image loss relative to its initial value (0 to 1),
/// right the mean point error (0 to 5 mm, or the next multiple of 5 mm above the largest
/// error), each seed a thin line; red prisms, blue quad strips. Grid lines every fifth of
/// the axis.
fn plot(curves: &[(Kind, Vec<Vec<Record>>)]) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let (pw, h, m) = (420u32, 360u32, 36u32);
    let w = 2 * pw;
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    // Whole millimetres, at least 5, so the five grid steps are round numbers (1 mm at 5 mm).
    let emax_mm = curves.iter().flat_map(|(_, r)| r.iter().flatten()).map(|r| r.error * 1e3).fold(0.0f64, f64::max);
    let emax = (emax_mm.ceil().max(5.0) / 5.0).ceil() * 5.0 * 1e-3;
    let steps = curves[0].1[0].len().max(2) - 1;
    for panel in 0..2u32 {
        let x0 = panel * pw;
        for k in 0..=5 {
            let y = (h - m) as f64 - (h - 2 * m) as f64 * k as f64 / 5.0;
            for x in x0 + m..x0 + pw - m {
                img.put_pixel(x, y as u32, image::Rgb([222, 222, 222]));
            }
        }
        for y in m..=h - m {
            img.put_pixel(x0 + m, y, image::Rgb([0, 0, 0]));
        }
        for x in x0 + m..x0 + pw - m {
            img.put_pixel(x, h - m, image::Rgb([0, 0, 0]));
        }
    }
    for (kind, runs) in curves {
        let col = if *kind == Kind::Prism { [200u8, 50, 30] } else { [30, 80, 200] };
        for run in runs {
            for panel in 0..2u32 {
                let value = |r: &Record| if panel == 0 { r.loss / run[0].loss } else { r.error / emax };
                let to_px = |i: usize, v: f64| {
                    let x = (panel * pw + m) as f64 + (pw - 2 * m) as f64 * i as f64 / steps as f64;
                    (x, (h - m) as f64 - (h - 2 * m) as f64 * v.clamp(0.0, 1.0))
                };
                for i in 1..run.len() {
                    let (a, b) = (to_px(i - 1, value(&run[i - 1])), to_px(i, value(&run[i])));
                    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) * 2.0).ceil() as usize + 1;
                    for t in 0..=n {
                        let f = t as f64 / n as f64;
                        let (x, y) = (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f);
                        for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                            let (px, py) = (x as u32 + dx, y as u32 + dy);
                            if px < w && py < h {
                                img.put_pixel(px, py, image::Rgb(col));
                            }
                        }
                    }
                }
            }
        }
    }
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(img).write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(bytes)
}
