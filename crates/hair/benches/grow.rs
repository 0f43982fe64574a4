//! Growth and interpolation benchmarks on the default head (numbers go to
//! docs/PERFORMANCE.md; targets: 3000 guides < 2 s, 100k dense < 5 s on 2 cores).
use criterion::{criterion_group, criterion_main, Criterion};
use strandhead_hair::{densify, grow_guides, GrowOptions, HairSpec};
use strandhead_spec::hair_words::Style;

fn bench(c: &mut Criterion) {
    let assets = strandhead_head::Assets::locate_or_fetch(None).expect("head assets");
    let head = strandhead_head::Head::build(&Default::default(), &assets).expect("head");
    let mut group = c.benchmark_group("hair");
    group.sample_size(10);
    for style in [Style::Crew, Style::LongWavy, Style::Afro] {
        let spec = HairSpec::for_style(style);
        group.bench_function(format!("grow_3000_guides/{}", style.name()), |b| {
            b.iter(|| grow_guides(&head, &spec, &GrowOptions::default()).unwrap())
        });
    }
    let spec = HairSpec::for_style(Style::LongWavy);
    let guides = grow_guides(&head, &spec, &GrowOptions::default()).unwrap();
    group.bench_function("dense_100k/long_wavy", |b| b.iter(|| densify(&head, &guides, 100_000, 1).unwrap()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
