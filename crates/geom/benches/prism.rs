//! Criterion benches of the strand-mesh kernels at the paper's size (3000 strands × 100
//! points, K = 4). Run: `cargo bench -p strandhead-geom --bench prism`.
//! `strandhead bench prism` reports the same numbers as one JSON line.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use strandhead_geom::prism::{self, PrismConfig, Radius, StrandMesh};
use strandhead_geom::prism_bench::{synthetic_groom, SYNTHETIC_CENTER};
use strandhead_geom::quad_strip;

fn bench(c: &mut Criterion) {
    let (strands, points, sides) = (3000, 100, 4);
    let hair = synthetic_groom(strands, points, 1);
    let cfg = PrismConfig { sides, center: SYNTHETIC_CENTER };
    let radius = Radius::Uniform(0.001);
    let mut mesh = StrandMesh::new();
    prism::prismatize_into(hair.points(), points, radius, &cfg, &mut mesh).unwrap();
    let grad_v: Vec<Vec3> = (0..mesh.positions().len()).map(|i| Vec3::splat((i % 13) as f32 - 6.0)).collect();
    let mut grad_p = vec![Vec3::ZERO; hair.num_points()];
    let mut grad_w = vec![0.0f32; strands];

    let mut g = c.benchmark_group("prism_3000x100_k4");
    g.sample_size(30);
    g.bench_function("forward", |b| {
        b.iter(|| prism::prismatize_into(hair.points(), points, radius, &cfg, &mut mesh).unwrap())
    });
    g.bench_function("backward", |b| {
        b.iter(|| {
            prism::prism_backward_into(hair.points(), points, radius, &cfg, &grad_v, &mut grad_p, &mut grad_w).unwrap()
        })
    });
    let mut strip = StrandMesh::new();
    g.bench_function("quad_strip_forward", |b| {
        b.iter(|| quad_strip::quad_strip_into(hair.points(), points, radius, Vec3::NEG_Z, &mut strip).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
