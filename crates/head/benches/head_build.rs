//! Head build time from cached assets (targets parsed once per process, as in a session
//! that builds several heads): `cargo bench -p strandhead-head --bench head_build`.

use criterion::{criterion_group, criterion_main, Criterion};
use strandhead_head::{Assets, BuildOptions, Head};

fn bench(c: &mut Criterion) {
    let assets = Assets::locate_or_fetch(None).expect("head assets");
    let spec = strandhead_spec::parse_prompt("A mature European woman with a straight nose").unwrap().head;
    // Warm the parsed-target cache.
    Head::build(&spec, &assets).unwrap();
    let mut g = c.benchmark_group("head");
    g.sample_size(10);
    g.bench_function("build_sdf128", |b| b.iter(|| Head::build(&spec, &assets).unwrap()));
    g.bench_function("build_sdf32", |b| {
        b.iter(|| Head::build_with(&spec, &assets, &BuildOptions::with_sdf_resolution(32)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
