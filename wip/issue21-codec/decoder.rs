//! Criterion bench of the committed codec's hand-written decoder at the paper's size:
//! forward + backward to the latents for 3000 strands × 100 points (docs/CODEC.md,
//! target ≤ 10 ms on 2 cores). Run: `RAYON_NUM_THREADS=2 cargo bench -p strandhead-codec
//! --bench decoder`.

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use strandhead_codec::fast::{DecoderTape, FastDecoder};

fn bench(c: &mut Criterion) {
    let codec = strandhead_codec::weights::load_default().expect("committed codec");
    let fast = FastDecoder::<f32>::from_codec(&codec).expect("fast decoder");
    let n = 3000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let z: Vec<f32> = (0..n * codec.latent_dim()).map(|_| rng.gen_range(-2.0..2.0)).collect();
    let (mut pts, mut gz, mut tape) = (Vec::new(), Vec::new(), DecoderTape::new());
    fast.forward(&z, &mut pts, &mut tape).unwrap();
    let g: Vec<f32> = (0..pts.len()).map(|i| ((i % 7) as f32 - 3.0) * 1e-3).collect();
    let mut group = c.benchmark_group(format!("decoder_3000_latent{}", codec.latent_dim()));
    group.sample_size(50);
    group.bench_function("forward", |b| b.iter(|| fast.forward(&z, &mut pts, &mut tape).unwrap()));
    group.bench_function("forward_backward", |b| {
        b.iter(|| {
            fast.forward(&z, &mut pts, &mut tape).unwrap();
            fast.backward(&mut tape, &g, &mut gz).unwrap();
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
