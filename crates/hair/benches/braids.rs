//! Braid, twist, loc and tie operators on 3000 guides on the default head (numbers go to
//! docs/PERFORMANCE.md; target: any of them ≤ 1.5 s on 2 cores, roots not included).
use criterion::{criterion_group, criterion_main, Criterion};
use strandhead_hair::braid_styles::{apply, finish, preset};
use strandhead_hair::roots::sample_roots;
use strandhead_spec::braid_words::BraidStyle;

fn bench(c: &mut Criterion) {
    let assets = strandhead_head::Assets::locate_or_fetch(None).expect("head assets");
    let head = strandhead_head::Head::build(&Default::default(), &assets).expect("head");
    let roots = sample_roots(&head, 3000, &|_, _| 1.0, 1);
    let lengths = vec![0.4; roots.len()];
    let rest = strandhead_geom::StrandSet::from_uniform(roots.iter().flat_map(|r| [r.position; 100]).collect(), 100)
        .expect("rest");
    let mut group = c.benchmark_group("braids");
    group.sample_size(10);
    for style in BraidStyle::ALL {
        let op = preset(style, 0.5, 1.0);
        group.bench_function(format!("3000_guides/{}", style.name()), |b| {
            b.iter(|| finish(&head, &apply(&head, &roots, &lengths, &op, 1), &rest, 100))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
