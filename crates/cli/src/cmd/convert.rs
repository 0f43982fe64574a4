//! `strandhead convert IN OUT`: hair between `.data`, `.ply`, `.obj`, `.usda` and `.abc`
//! (Alembic, Unreal's groom schema, one group "hair"), chosen by extension. Per-strand colour, width and root UV are carried where both formats have
//! them; what the output format cannot hold is reported, never silently lost.

use anyhow::Context;
use std::path::PathBuf;
use strandhead_io::{read_groom, write_groom_with, HairFormat, UsdOptions, STRAND_EXTENSIONS};

/// Arguments of `strandhead convert`.
#[derive(clap::Args)]
pub struct Args {
    /// Input strands (.data, .ply, .obj, .usda, .abc).
    pub input: PathBuf,
    /// Output strands (.data, .ply, .obj, .usda, .abc); written atomically.
    pub output: PathBuf,
    /// Strand width in metres written to USD and Alembic when the input has no per-strand widths.
    #[arg(long, default_value_t = 7e-5)]
    pub width: f32,
}

/// Runs the conversion and prints what was read and written.
pub fn run(a: Args) -> anyhow::Result<()> {
    let out_format = HairFormat::from_path(&a.output)
        .with_context(|| format!("{}: unknown output extension; supported: {STRAND_EXTENSIONS}", a.output.display()))?;
    anyhow::ensure!(a.width.is_finite() && a.width >= 0.0, "--width must be a finite, non-negative number of metres");
    // IoError messages already name the file and the place in it.
    let groom = read_groom(&a.input)?;
    let s = &groom.strands;
    let short = s.iter().filter(|p| p.len() < 2).count();
    println!("read {}: {} strands, {} points", a.input.display(), s.num_strands(), s.num_points());
    let opts = UsdOptions { default_width: a.width, ..Default::default() };
    write_groom_with(&a.output, &groom, &opts)?;
    let drops_short = matches!(out_format, HairFormat::Obj | HairFormat::Usda | HairFormat::Abc);
    let (strands, points) = if drops_short {
        (s.num_strands() - short, s.iter().filter(|p| p.len() >= 2).map(|p| p.len()).sum())
    } else {
        (s.num_strands(), s.num_points())
    };
    println!("wrote {}: {strands} strands, {points} points", a.output.display());
    if drops_short && short > 0 {
        println!("note: {short} strands with fewer than 2 points were dropped (the output format cannot hold them)");
    }
    let has_attrs = groom.colors.is_some() || groom.widths.is_some() || groom.root_uv.is_some();
    if has_attrs && matches!(out_format, HairFormat::Data | HairFormat::Obj) {
        println!("note: per-strand colour/width/root UV were not written (the output format cannot hold them)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use strandhead_geom::StrandSet;

    #[test]
    fn converts_through_every_format_and_back() {
        let dir = std::env::temp_dir().join(format!("strandhead-convert-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = StrandSet::new();
        s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.05), Vec3::new(0.01, 1.5, 0.1)]);
        s.push_strand(&[]);
        s.push_strand(&[Vec3::new(0.1, 1.7, 0.0), Vec3::new(0.1, 1.6, 0.0)]);
        let src = dir.join("in.data");
        strandhead_io::write_strands(&src, &s).unwrap();
        for ext in ["ply", "obj", "usda", "abc"] {
            let mid = dir.join(format!("mid.{ext}"));
            run(Args { input: src.clone(), output: mid.clone(), width: 7e-5 }).unwrap();
            let back = dir.join(format!("back_{ext}.data"));
            run(Args { input: mid, output: back.clone(), width: 7e-5 }).unwrap();
            let want = if ext == "ply" { s.clone() } else { s.filter(|_, p| p.len() >= 2) };
            let got = strandhead_io::read_strands(&back).unwrap();
            assert_eq!(got.offsets(), want.offsets(), "{ext}");
            // .abc stores centimetres: metres come back to within float rounding.
            let tol = if ext == "abc" { 1e-6 } else { 0.0 };
            assert!(got.points().iter().zip(want.points()).all(|(a, b)| (*a - *b).abs().max_element() <= tol), "{ext}");
        }
        let e = run(Args { input: src.clone(), output: dir.join("x.fbx"), width: 7e-5 }).unwrap_err();
        assert!(format!("{e:#}").contains("supported: .data, .ply, .obj, .usda, .abc"), "{e:#}");
        let e = run(Args { input: dir.join("missing.data"), output: dir.join("x.ply"), width: 7e-5 }).unwrap_err();
        assert!(format!("{e:#}").contains("missing.data"), "{e:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
