//! `strandhead styles`: the hairstyle library with each generator's parameters.

use anyhow::Result;
use strandhead_hair::StyleParams;
use strandhead_spec::hair_words::{HairSpec, Style};

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object per style instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    use std::fmt::Write as _;
    let mut out = String::new();
    if !a.json {
        writeln!(
            out,
            "{:16} {:9} {:28} {:>8} {:>9} {:>6} {:>6} {:>6} {:>6}  default length / curl",
            "style", "flow", "cut", "length_m", "curl", "lift", "bend", "clump", "noise"
        )?;
    }
    for style in Style::ALL {
        let spec = HairSpec::for_style(style);
        let p = StyleParams::from_spec(&spec);
        if a.json {
            writeln!(out, "{}", serde_json::to_string(&p)?)?;
            continue;
        }
        let cut = match p.cut {
            strandhead_hair::style::Cut::Length => "length profile".to_string(),
            strandhead_hair::style::Cut::Plane { above_chin, back_rise } => {
                format!("plane {above_chin:+.3} m at chin, back {back_rise:+.2}")
            }
        };
        writeln!(
            out,
            "{:16} {:9} {:28} {:>8.3} {:>9.4} {:>6.2} {:>6.3} {:>6.2} {:>6.2}  {} / {} (C_target {})",
            style.name(),
            format!("{:?}", p.flow).to_lowercase(),
            cut,
            p.length_m,
            p.curl_radius,
            p.lift,
            p.bend,
            p.clump_strength,
            p.noise,
            spec.length.name(),
            spec.curliness.name(),
            spec.c_target
        )?;
    }
    // A closed pipe (`strandhead styles | head`) is not an error.
    match std::io::Write::write_all(&mut std::io::stdout().lock(), out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
