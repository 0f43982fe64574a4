//! Numbers behind the looks problems the contact sheet shows, per style:
//! `cargo run --release -p strandhead-hair --example looks -- [GUIDES] [STYLE...]`
//! (`PROMPTS=file` grows the hair of each prompt line instead).
//! - hook: fraction of guides whose last 5 % rises while the tip is below the root, then of
//!   dense strands hanging 5 cm or more whose last 5 % is within 17° of horizontal or rises;
//! - fin: for a strip (mohawk), the x half-width of the tips over that of the roots;
//! - cross: mean angle (degrees) between a dense strand's root-to-tip chord and its nearest
//!   guide's (dense noise that crosses neighbours: crosshatch, speckles on short hair);
//! - jumps: guides with a segment over 5× their median (a point thrown by a push-out);
//! - C, CS_ori, clearance from `metrics::measure`.
use strandhead_hair::{densify, grow_guides, metrics, GrowOptions, HairSpec};
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let guides: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let styles: Vec<Style> = if args.len() > 2 {
        args[2..].iter().filter_map(|s| Style::from_name(s)).collect()
    } else {
        Style::ALL.to_vec()
    };
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    // PROMPTS=file: one prompt per line instead of the styles' default specs.
    let specs: Vec<(String, HairSpec)> = match std::env::var("PROMPTS") {
        Ok(file) => std::fs::read_to_string(&file)?
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| strandhead_spec::parse_prompt(l).map(|s| (l.chars().take(40).collect(), s.hair)))
            .collect::<Result<_, _>>()?,
        Err(_) => styles.iter().map(|&s| (s.name().to_string(), HairSpec::for_style(s))).collect(),
    };
    for (name, spec) in specs {
        if spec.is_bald() {
            continue;
        }
        let g = grow_guides(&head, &spec, &GrowOptions { guides, points: 100, seed: 1 })?;
        let uv: Vec<_> = g.roots.iter().map(|r| r.uv).collect();
        let m = metrics::measure(&head, &g.strands, &uv, &spec);
        let n = g.strands.num_strands();
        let mut hooks = 0usize;
        let (mut root_x, mut tip_x) = (0.0f32, 0.0f32);
        let cx = g.roots.iter().map(|r| r.position.x).sum::<f32>() / n as f32;
        for s in g.strands.iter() {
            let k = s.len();
            let tail = s[k - 1] - s[k - 1 - k / 20];
            if tail.y > 0.0 && s[k - 1].y < s[0].y {
                hooks += 1;
            }
            root_x += (s[0].x - cx).abs();
            tip_x += (s[k - 1].x - cx).abs();
        }
        // Guides with a segment five times their median: a point thrown by a push-out.
        let jumps = g
            .strands
            .iter()
            .filter(|s| {
                let mut segs: Vec<f32> = s.windows(2).map(|w| w[0].distance(w[1])).collect();
                let longest = segs.iter().copied().fold(0.0f32, f32::max);
                segs.sort_by(f32::total_cmp);
                longest > 5.0 * segs[segs.len() / 2]
            })
            .count();
        let d = densify(&head, &g, 5 * guides, 2)?;
        let mut cross = 0.0f64;
        let mut dense_hooks = 0usize;
        for (i, s) in d.strands.iter().enumerate() {
            let k = s.len();
            let tail = (s[k - 1] - s[k - 1 - k / 20]).normalize_or_zero();
            if tail.y > -0.3 && s[k - 1].y < s[0].y - 0.05 {
                dense_hooks += 1;
            }
            let gs = g.strands.strand(d.nearest_guide[i] as usize);
            let a = (s[s.len() - 1] - s[0]).normalize_or_zero();
            let b = (gs[gs.len() - 1] - gs[0]).normalize_or_zero();
            cross += a.dot(b).clamp(-1.0, 1.0).acos().to_degrees() as f64;
        }
        println!(
            "{:40} C {:.4}/{:.3} cs {:.3} clear {:.2}mm face {:.4} hook {:.3}/{:.3} fin {:.2} cross {:.1}deg jumps {} len {:.3}",
            name,
            m.c_mean,
            m.c_target,
            m.cs_ori,
            m.min_clearance_m * 1e3,
            m.face_fraction,
            hooks as f32 / n as f32,
            dense_hooks as f32 / d.strands.num_strands().max(1) as f32,
            tip_x / root_x.max(1e-9),
            cross / d.strands.num_strands().max(1) as f64,
            jumps,
            m.mean_length_m,
        );
    }
    Ok(())
}
