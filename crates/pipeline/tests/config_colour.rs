use strandhead_pipeline::colour::ColourModel;
use strandhead_pipeline::config::ColourConfig;
use strandhead_pipeline::Config;
use strandhead_spec::hair_words::{color_by_name, srgb_to_linear};

#[test]
fn config_round_trips_through_toml_and_keeps_the_paper_weights() {
    let c = Config::default();
    assert_eq!(
        (c.weights.ori, c.weights.cur, c.weights.bbox, c.weights.face, c.weights.colli),
        (1e4, 1e4, 1e3, 1e3, 1e3)
    );
    let back = Config::from_toml(&c.to_toml(), "x").unwrap();
    assert_eq!(back, c);
    // A partial file takes the defaults for the rest.
    let p = Config::from_toml("[optimise]\niterations = 7\n", "p.toml").unwrap();
    assert_eq!(p.optimise.iterations, 7);
    assert_eq!(p.guides.strands, 3000);
}

#[test]
fn bad_config_values_are_errors_naming_the_key() {
    for (text, key) in [
        ("[optimise]\niteratons = 7\n", "iteratons"),
        ("[guides]\nstrands = 0\n", "guides.strands"),
        ("[guides]\nstrands = 1000000000\n", "guides.strands"),
        ("[weights]\nori = -1.0\n", "weights.ori"),
        ("[optimise]\nlr = nan\n", "optimise.lr"),
        ("[fit]\nresolution = 1\n", "fit.resolution"),
        ("[optimise]\nbeta1 = 1.0\n", "optimise.beta1"),
        ("not toml at all [", "bad.toml"),
    ] {
        let e = Config::from_toml(text, "bad.toml").unwrap_err().to_string();
        assert!(e.contains(key), "{text:?}: {e}");
    }
}

#[test]
fn learning_rate_drops_apply_cumulatively() {
    let mut c = Config::default();
    c.optimise.lr = 1.0;
    c.optimise.lr_drops = vec![(0.5, 0.1), (0.75, 0.5)];
    assert_eq!(c.lr_at(0, 100), 1.0);
    assert!((c.lr_at(50, 100) - 0.1).abs() < 1e-12);
    assert!((c.lr_at(80, 100) - 0.05).abs() < 1e-12);
}

fn lum(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

#[test]
fn natural_colour_varies_around_the_spec_colour_with_dark_roots() {
    let col = color_by_name("chestnut brown").unwrap();
    let m = ColourModel::new(&col, &ColourConfig::default());
    let s = m.strands(2000, 5);
    assert_eq!(s, m.strands(2000, 5), "deterministic for a seed");
    assert_ne!(s, m.strands(2000, 6));
    let target = col.srgb.map(srgb_to_linear);
    let mean = s.iter().fold([0.0f32; 3], |a, c| {
        let x = c.mean();
        [a[0] + x[0], a[1] + x[1], a[2] + x[2]]
    });
    let mean = mean.map(|v| v / s.len() as f32);
    for k in 0..3 {
        assert!((mean[k] - target[k]).abs() < 0.25 * target[k] + 0.003, "channel {k}: {mean:?} vs {target:?}");
    }
    // Red dominates blue in chestnut; every root is darker than its tip.
    assert!(mean[0] > 2.0 * mean[2]);
    assert!(s.iter().all(|c| lum(c.root) < lum(c.tip)));
    // Real variation between strands.
    let l: Vec<f32> = s.iter().map(|c| lum(c.mean())).collect();
    let mu = l.iter().sum::<f32>() / l.len() as f32;
    let sd = (l.iter().map(|x| (x - mu) * (x - mu)).sum::<f32>() / l.len() as f32).sqrt();
    assert!(sd > 0.05 * mu, "sd {sd} mean {mu}");
}

#[test]
fn grey_is_a_mix_of_white_and_pigmented_strands() {
    let col = color_by_name("gray").unwrap();
    let m = ColourModel::new(&col, &ColourConfig::default());
    let s = m.strands(4000, 1);
    let white = s.iter().filter(|c| lum(c.mean()) > 0.5).count() as f32 / s.len() as f32;
    let dark = s.iter().filter(|c| lum(c.mean()) < 0.15).count() as f32 / s.len() as f32;
    assert!(white > 0.3 && white < 0.9, "white share {white}");
    assert!(dark > 0.05, "dark share {dark}");
    // Without the mix, grey is one tone.
    let uni = ColourModel::new(&col, &ColourConfig { grey_mix: false, ..ColourConfig::default() }).strands(500, 1);
    assert!(uni.iter().all(|c| lum(c.mean()) > 0.1 && lum(c.mean()) < 0.6));
}

#[test]
fn dyed_magenta_keeps_its_hue() {
    let col = color_by_name("magenta").unwrap();
    let s = ColourModel::new(&col, &ColourConfig::default()).strands(500, 2);
    for c in &s {
        let x = c.mean();
        assert!(x[0] > x[1] * 3.0 && x[2] > x[1] * 1.5, "{x:?}");
    }
}
