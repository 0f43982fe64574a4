//! NstDecoder's dL/dmap against finite differences, and the least-squares map init.

use glam::{Vec2, Vec3};
use strandhead_codec::nst::Bilinear;
use strandhead_codec::{solve_map, CodecConfig, NstDecoder, RootFrame, StrandCodec};

fn setup() -> (StrandCodec, Vec<Vec2>, Vec<Vec3>, Vec<RootFrame>) {
    let cfg = CodecConfig { latent: 8, decoder_hidden: 16, encoder_hidden: 16, ..CodecConfig::default() };
    let codec = StrandCodec::init(cfg, 3).unwrap();
    let uvs = vec![Vec2::new(0.2, 0.3), Vec2::new(0.7, 0.6), Vec2::new(0.45, 0.8)];
    // Roots near the origin so f32 point values keep their precision in the finite differences.
    let roots = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.005, 0.002, 0.001), Vec3::new(-0.003, -0.001, 0.004)];
    let frames: Vec<RootFrame> = [Vec3::Y, Vec3::new(0.3, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.4)]
        .iter()
        .map(|n| RootFrame::from_normal_tangent(*n, Vec3::X).unwrap())
        .collect();
    (codec, uvs, roots, frames)
}

#[test]
fn map_gradient_matches_finite_differences() {
    let (codec, uvs, roots, frames) = setup();
    let dec = NstDecoder::new(&codec, &uvs, &roots, &frames, 4).unwrap();
    let map: Vec<f32> = (0..dec.map_len()).map(|i| ((i * 37 % 17) as f32 / 17.0 - 0.5) * 0.8).collect();
    // L = Σ w·p with fixed pseudo-random weights w per point coordinate.
    let w: Vec<Vec3> =
        (0..300).map(|i| Vec3::new((i % 7) as f32 - 3.0, (i % 5) as f32 - 2.0, (i % 3) as f32 - 1.0)).collect();
    let loss = |m: &[f32]| -> f64 {
        let s = dec.decode(m).unwrap();
        s.points().iter().zip(&w).map(|(p, w)| (p.dot(*w)) as f64).sum()
    };
    let fwd = dec.forward(&map).unwrap();
    assert_eq!(fwd.strands.num_strands(), 3);
    assert_eq!(fwd.strands.points(), dec.decode(&map).unwrap().points(), "forward and decode agree");
    let g = dec.backward(fwd, &w).unwrap();
    let h = 1e-2f32;
    let gmax = g.iter().fold(0.0f32, |a, v| a.max(v.abs()));
    assert!(gmax > 0.0);
    let mut checked = 0;
    for i in (0..map.len()).step_by(3) {
        if g[i].abs() < 0.05 * gmax {
            continue;
        }
        let mut a = map.clone();
        a[i] += h;
        let mut b = map.clone();
        b[i] -= h;
        let fd = (loss(&a) - loss(&b)) / (2.0 * h as f64);
        let rel = (fd - g[i] as f64).abs() / fd.abs().max(g[i].abs() as f64);
        assert!(rel < 0.03, "texel float {i}: analytic {} vs finite difference {fd}", g[i]);
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} non-zero gradient entries checked");
    // Texels no root samples get no gradient.
    let bil_far = (0..map.len()).filter(|&i| g[i] == 0.0).count();
    assert!(bil_far > 0);
    assert!(dec.backward(dec.forward(&map).unwrap(), &w[..10]).is_err(), "wrong gradient length is an error");
    assert!(dec.forward(&map[..5]).is_err(), "wrong map length is an error");
}

#[test]
fn least_squares_map_reproduces_latents_better_than_the_splat() {
    // Many roots per texel with different latents: the splat averages them, the solve fits.
    let n = 200;
    let uvs: Vec<Vec2> = (0..n).map(|i| Vec2::new((i as f32 * 0.618) % 1.0, (i as f32 * 0.377) % 1.0)).collect();
    let c = 4;
    let z: Vec<f32> = (0..n * c).map(|k| ((k / c) as f32 * 0.3 + (k % c) as f32).sin()).collect();
    let r = 24;
    let b = Bilinear::new(&uvs, r, candle_core::DType::F32).unwrap();
    let solved = solve_map(&b, &z, r, c, 1e-3, 300).unwrap();
    let err = |m: &[f32]| -> f32 {
        let s = b.sample_host(m, c);
        s.iter().zip(&z).map(|(a, b)| (a - b).abs()).sum::<f32>() / z.len() as f32
    };
    // The splat is what solve_map starts from (0 iterations).
    let splat = solve_map(&b, &z, r, c, 1e-3, 0).unwrap();
    assert!(err(&solved) < 0.5 * err(&splat), "solved {} vs splat {}", err(&solved), err(&splat));
    assert!(solve_map(&b, &z, r, c, 0.0, 10).is_err(), "zero smoothness is refused");
    assert!(solve_map(&b, &z[..7], r, c, 1e-3, 10).is_err());
}
