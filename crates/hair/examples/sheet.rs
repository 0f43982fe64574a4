//! Grows every style on the default head and writes a contact sheet:
//! `cargo run -p strandhead-hair --example sheet -- OUT.png [GUIDES] [STYLE...]`
//! (env: VIEW_W view width, DENSE dense strands, COLS columns, COLOR a colour word).
use strandhead_hair::{grow_guides, metrics, GrowOptions, HairSpec};
use strandhead_render::preview::{hair_scene, shaded_views};
use strandhead_render::sheet::contact_sheet;
use strandhead_spec::hair_words::Style;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).cloned().unwrap_or_else(|| "styles.png".into());
    let guides: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3000);
    // View size: small enough that the committed sheet stays well under 1.5 MB.
    let view_w: u32 = std::env::var("VIEW_W").ok().and_then(|s| s.parse().ok()).unwrap_or(150);
    let dense: usize = std::env::var("DENSE").ok().and_then(|s| s.parse().ok()).unwrap_or(15000);
    let styles: Vec<Style> = if args.len() > 3 {
        args[3..].iter().filter_map(|s| Style::from_name(s)).collect()
    } else {
        Style::ALL.to_vec()
    };
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    let mut cells = Vec::new();
    for style in styles {
        let mut spec = HairSpec::for_style(style);
        // COLOR=<colour word> renders every style in that colour (colour checks).
        if let Ok(name) = std::env::var("COLOR") {
            spec.color = strandhead_spec::hair_words::color_by_name(&name).ok_or(format!("unknown colour {name}"))?;
        }
        let t = std::time::Instant::now();
        let g = grow_guides(&head, &spec, &GrowOptions { guides, points: 100, seed: 1 })?;
        let dt = t.elapsed().as_secs_f32();
        let uv: Vec<_> = g.roots.iter().map(|r| r.uv).collect();
        let m = metrics::measure(&head, &g.strands, &uv, &spec);
        println!(
            "{:16} {:5.2}s len {:.3} ({:.3}-{:.3}) C {:.4}/{:.3} cs {:.3} inside {} face {:.4} roots_off {} fail {:?}",
            style.name(),
            dt,
            m.mean_length_m,
            m.length_range_m.0,
            m.length_range_m.1,
            m.c_mean,
            m.c_target,
            m.cs_ori,
            m.points_inside_head,
            m.face_fraction,
            m.roots_off_scalp,
            m.checks.failed()
        );
        let t = std::time::Instant::now();
        let d = strandhead_hair::densify(&head, &g, dense, 2)?;
        println!(
            "   dense {} in {:.2}s, blended {:.2}",
            d.strands.num_strands(),
            t.elapsed().as_secs_f32(),
            d.blended_fraction
        );
        // Front, right side and back, through the project's preview renderer.
        let c = spec.color.srgb.map(strandhead_render::image::srgb_to_linear);
        let (sub, _) = strandhead_render::preview::stride_subset(&d.strands, 2500);
        let (scene, ctr, r) = hair_scene(&head.mesh, head.skin_srgb, &sub, &[c], &[c])?;
        let views = shaded_views(&scene, ctr, r, &[(0.0, 0.0), (-90.0, 0.0), (180.0, 0.0)], view_w as usize)?;
        cells.push((style.name().to_string(), strandhead_render::image::Image::grid(&views, 3)?));
    }
    let columns: usize = std::env::var("COLS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    contact_sheet(&cells, columns.max(1))?.save_png(std::path::Path::new(&out))?;
    Ok(())
}
