//! Times the head's SDF grid builders and measures their error against the exact BVH SDF on
//! random points within bands around the surface (the numbers in docs/HEAD.md):
//!
//! `cargo run --release -p strandhead-head --example sdf_accuracy -- "a man" 128`
//!
//! Environment: `BF=<factor> BC=<crease>` override the head grid's bricks (`BF=0`: none;
//! with `FACE_BRICKS=1` the face volume's too); `WORST=<mm>` lists the points erring more.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use std::time::Instant;
use strandhead_head::{sdf_grid, Assets, BuildOptions, Head, MeshSdf, SdfGrid};

/// Error statistics (mm) of `grid` against `exact` on points offset along the face normal by
/// a distance in `band` (metres, signed ranges allowed).
fn errors(
    mesh: &strandhead_geom::TriMesh,
    grid: &dyn Fn(Vec3) -> f32,
    exact: &MeshSdf,
    band: (f32, f32),
) -> (f32, f32, f32) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut errs = Vec::new();
    for _ in 0..20000 {
        let f = mesh.faces[rng.gen_range(0..mesh.faces.len())];
        let [a, b, c] = f.map(|v| mesh.positions[v as usize]);
        let (u, v): (f32, f32) = (rng.gen(), rng.gen());
        let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
        let n = (b - a).cross(c - a).normalize_or_zero();
        let p = a + (b - a) * u + (c - a) * v + n * rng.gen_range(band.0..band.1);
        errs.push((grid(p) - exact.distance(p)).abs());
        if errs[errs.len() - 1]
            > 1e-3 * std::env::var("WORST").ok().and_then(|s| s.parse::<f32>().ok()).unwrap_or(f32::INFINITY)
        {
            println!(
                "    err {:.3} mm at {p}: grid {:.5} exact {:.5}",
                1e3 * errs[errs.len() - 1],
                grid(p),
                exact.distance(p)
            );
        }
    }
    errs.sort_by(f32::total_cmp);
    let mean = errs.iter().sum::<f32>() / errs.len() as f32;
    (1e3 * mean, 1e3 * errs[errs.len() * 99 / 100], 1e3 * errs[errs.len() - 1])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let prompt = args.get(1).cloned().unwrap_or_else(|| "a man".into());
    let res: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(128);
    let band_cells: f32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(sdf_grid::DEFAULT_BAND_CELLS);
    let propagate: f32 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(sdf_grid::DEFAULT_PROPAGATE);
    let old = args.iter().any(|a| a == "--old");
    let assets = Assets::locate_or_fetch(None)?;
    let spec = strandhead_spec::parse_prompt(&prompt)?.head;
    let head = Head::build_with(&spec, &assets, &BuildOptions::with_sdf_resolution(8))?;
    let head_opts = sdf_grid::GridOptions { band_cells, propagate, ..strandhead_head::head_grid_options(res) };
    let face_res: usize = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(strandhead_head::FACE_SDF_RESOLUTION);
    let face_opts = sdf_grid::GridOptions { band_cells, propagate, ..strandhead_head::face_grid_options(face_res) };
    for (name, mesh, opts) in [("head", &head.mesh, head_opts), ("face volume", &head.face_volume, face_opts)] {
        let margin = opts.margin;
        let exact = MeshSdf::new(mesh);
        let t = Instant::now();
        // Brick overrides: `BF=<factor> BC=<crease>` (head grid only unless FACE_BRICKS is set).
        let mut opts = opts;
        if name == "head" || std::env::var_os("FACE_BRICKS").is_some() {
            let env = |k: &str| std::env::var(k).ok();
            opts.brick_factor = env("BF").and_then(|s| s.parse().ok()).unwrap_or(opts.brick_factor);
            opts.brick_crease = env("BC").and_then(|s| s.parse().ok()).unwrap_or(opts.brick_crease);
        }
        let g = sdf_grid::from_mesh(mesh, &opts)?;
        let dt = t.elapsed().as_secs_f64();
        println!(
            "{name}: {:?} nodes, {} bricks, cell {:.2} mm, band {:.2} mm, built in {:.3} s",
            g.dims,
            g.bricks.len(),
            1e3 * g.cell,
            1e3 * g.exact_band,
            dt
        );
        if args.iter().any(|a| a == "--no-errors") {
            continue;
        }
        for band in [(-0.02, 0.02), (0.0, 0.02), (0.02, 0.05)] {
            let (mean, p99, max) = errors(mesh, &|p| g.value(p), &exact, band);
            println!("  offsets {:+.3}..{:+.3} m: mean {mean:.3} mm, p99 {p99:.3} mm, max {max:.3} mm", band.0, band.1);
        }
        if args.iter().any(|a| a == "--nodes") {
            worst_nodes(&g, &exact, 8);
        }
        if old {
            let t = Instant::now();
            let (lo, hi) = mesh.bounds().unwrap();
            let g = SdfGrid::from_sdf(
                &exact,
                lo - Vec3::splat(margin),
                hi + Vec3::splat(margin),
                res,
                strandhead_geom::sdf::DEFAULT_EXACT_BAND,
            )?;
            println!("  old builder: {:?}, {:.3} s", g.dims, t.elapsed().as_secs_f64());
            for band in [(-0.02, 0.02), (0.0, 0.02), (0.02, 0.05)] {
                let (mean, p99, max) = errors(mesh, &|p| g.value(p), &exact, band);
                println!(
                    "  offsets {:+.3}..{:+.3} m: mean {mean:.3} mm, p99 {p99:.3} mm, max {max:.3} mm",
                    band.0, band.1
                );
            }
        }
    }
    Ok(())
}

#[allow(dead_code)]
pub fn worst_nodes(grid: &SdfGrid, exact: &MeshSdf, n: usize) {
    let [nx, ny, _] = grid.dims;
    let mut errs: Vec<(f32, usize)> = grid
        .values
        .iter()
        .enumerate()
        .map(|(q, &v)| {
            let p =
                grid.origin + Vec3::new((q % nx) as f32, ((q / nx) % ny) as f32, (q / (nx * ny)) as f32) * grid.cell;
            let e = exact.distance(p);
            (if e.abs() < 0.02 { (v - e).abs() } else { 0.0 }, q)
        })
        .collect();
    errs.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(e, q) in errs.iter().take(n) {
        let p = grid.origin + Vec3::new((q % nx) as f32, ((q / nx) % ny) as f32, (q / (nx * ny)) as f32) * grid.cell;
        println!("  node err {:.3} mm at {p} grid {} exact {}", 1e3 * e, grid.values[q], exact.distance(p));
    }
}
