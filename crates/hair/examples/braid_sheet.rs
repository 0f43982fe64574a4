//! Grows every braided, twisted, locked and tied preset on the default head and writes a
//! contact sheet (front / side / back), with a line of measurements per style:
//! `cargo run --release -p strandhead-hair --example braid_sheet -- OUT.png [GUIDES] [PRESET...]`
//! (env: VIEW_W view width, COLS columns, CURL 0..1, LENGTH metres, COLOR a colour word).
use strandhead_hair::braid_styles::{apply, finish, preset};
use strandhead_hair::roots::sample_roots;
use strandhead_hair::HeadSurface;
use strandhead_render::preview::{hair_scene, shaded_views};
use strandhead_render::sheet::contact_sheet;
use strandhead_spec::braid_words::BraidStyle;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).cloned().unwrap_or_else(|| "braids.png".into());
    let guides: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let env = |k: &str, d: f32| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
    let view_w = env("VIEW_W", 150.0) as u32;
    let curl = env("CURL", 0.5);
    let length = env("LENGTH", 0.4);
    let styles: Vec<BraidStyle> = if args.len() > 3 {
        args[3..]
            .iter()
            .map(|s| BraidStyle::from_name(s).ok_or(format!("unknown style {s}")))
            .collect::<Result<_, _>>()?
    } else {
        BraidStyle::ALL.to_vec()
    };
    let color = match std::env::var("COLOR") {
        Ok(c) => strandhead_spec::hair_words::color_by_name(&c).ok_or(format!("unknown colour {c}"))?,
        Err(_) => strandhead_spec::hair_words::color_by_name("dark brown").expect("dark brown"),
    };
    let assets = strandhead_head::Assets::locate_or_fetch(None)?;
    let head = strandhead_head::Head::build(&Default::default(), &assets)?;
    let roots = sample_roots(&head, guides, &|_, _| 1.0, 1);
    let lengths = vec![length; roots.len()];
    let mut cells = Vec::new();
    for style in styles {
        let name = style.name();
        let op = preset(style, curl, 1.0);
        let t = std::time::Instant::now();
        let b = apply(&head, &roots, &lengths, &op, 1);
        let rest =
            strandhead_geom::StrandSet::from_uniform(roots.iter().flat_map(|r| [r.position; 100]).collect(), 100)?;
        let strands = finish(&head, &b, &rest, 100);
        let dt = t.elapsed().as_secs_f32();
        let inside = strands.points().iter().filter(|p| head.head_sdf(**p).0 < 0.0).count();
        let reach = strands.points().iter().map(|p| head.scalp_distance(*p)).fold(0.0f32, f32::max);
        println!(
            "{name:18} {dt:5.2}s  {} strands, {inside} points inside the head, max {reach:.3} m from the scalp",
            strands.num_strands()
        );
        // Front, right side and back, through the project's preview renderer.
        let c = color.srgb.map(strandhead_render::image::srgb_to_linear);
        let (scene, ctr, r) = hair_scene(&head.mesh, head.skin_srgb, &strands, &[c], &[c])?;
        let views = shaded_views(&scene, ctr, r, &[(0.0, 0.0), (-90.0, 0.0), (180.0, 0.0)], view_w as usize)?;
        cells.push((name.to_string(), strandhead_render::image::Image::grid(&views, 3)?));
    }
    let columns = env("COLS", 3.0) as usize;
    contact_sheet(&cells, columns.max(1))?.save_png(std::path::Path::new(&out))?;
    Ok(())
}
