//! `strandhead prism IN -o OUT.(obj|ply)`: differentiable prismatization (or the
//! camera-facing quad-strip baseline) of a strand file into a triangle mesh.
//!
//! Input strands with fewer than two points (USC-HairSalon's empty roots) are skipped; the
//! written `strand_id` attribute (PLY) keeps the input's strand indices. The kernels need
//! the same number of points in every strand: uniform input is used as it is, other
//! input is resampled by arc length to `--points` (default: the largest point count in
//! the file), and a note says so.

use anyhow::{bail, Context};
use glam::Vec3;
use std::path::PathBuf;
use strandhead_geom::prism::{self, PrismConfig, Radius, StrandMesh};
use strandhead_geom::quad_strip;
use strandhead_io::{MeshExtras, VertexAttribute};

/// Points per strand above which `--points` (or the input's largest strand) is refused:
/// far beyond real grooms, and it bounds the resampled buffer.
const MAX_POINTS_PER_STRAND: usize = 100_000;

#[derive(clap::Args)]
pub struct Args {
    /// Strand file (.data, .ply, .obj, .usda).
    pub input: PathBuf,
    /// Output mesh (.obj or .ply; PLY also stores normals, strand_id and point_index).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Prism sides K (≥ 3 closed prisms, 2 flat ribbons).
    #[arg(long, default_value_t = 4)]
    pub sides: usize,
    /// Strand radius in metres.
    #[arg(long, default_value_t = 0.001)]
    pub radius: f32,
    /// Reference centre "X,Y,Z" for the prism frames (default: centre of the bounding box of
    /// all strand points).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub center: Option<Vec3>,
    /// Build NeuralHaircut's camera-facing quad strips instead of prisms.
    #[arg(long)]
    pub quad_strip: bool,
    /// Viewing direction "X,Y,Z" of the camera the quad strips face (from the camera into
    /// the scene; the default looks at the face from the front).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, default_value = "0,0,-1")]
    pub view_dir: Vec3,
    /// Resample every strand to this many points first (default: only when the strands
    /// are not uniform, to the largest point count).
    #[arg(long)]
    pub points: Option<usize>,
}

/// Parses "X,Y,Z" into a finite vector.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z (three comma-separated numbers), got {s:?}"));
    }
    let mut v = [0.0f32; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p.parse().map_err(|_| format!("{p:?} is not a number (in {s:?})"))?;
        if !o.is_finite() {
            return Err(format!("{p:?} is not finite (in {s:?})"));
        }
    }
    Ok(Vec3::from_array(v))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !a.quad_strip && a.sides < 2 {
        bail!("--sides must be at least 2 (got {})", a.sides);
    }
    if !(a.radius.is_finite() && a.radius >= 0.0) {
        bail!("--radius must be a finite number ≥ 0 (got {})", a.radius);
    }
    if a.quad_strip && a.view_dir.length_squared() == 0.0 {
        bail!("--view-dir must not be zero");
    }
    let input = strandhead_io::read_strands(&a.input).with_context(|| format!("reading {}", a.input.display()))?;
    input.check_finite().with_context(|| format!("in {}", a.input.display()))?;

    // Keep strands that have a direction, remembering their input index.
    let kept: Vec<usize> = (0..input.num_strands()).filter(|&i| input.strand_len(i) >= 2).collect();
    if kept.is_empty() {
        bail!("{} has no strand with at least two points ({} strands)", a.input.display(), input.num_strands());
    }
    let mut strands = input.filter(|i, _| input.strand_len(i) >= 2);
    let longest = kept.iter().map(|&i| input.strand_len(i)).max().unwrap_or(2);
    let target = match (a.points, strands.uniform_points()) {
        (Some(p), _) => Some(p),
        (None, Some(_)) => None,
        (None, None) => {
            eprintln!("note: strands have different point counts; resampling all to {longest} points");
            Some(longest)
        }
    };
    if let Some(p) = target {
        if !(2..=MAX_POINTS_PER_STRAND).contains(&p) {
            bail!("points per strand must be in 2..={MAX_POINTS_PER_STRAND} (got {p})");
        }
        strands = strands.resample(p);
    }
    let p = strands.uniform_points().context("strands are not uniform after resampling")?;
    let center = match a.center {
        Some(c) => c,
        None => {
            let (lo, hi) = input.bounds().context("input has no points")?;
            (lo + hi) * 0.5
        }
    };

    let mut mesh = StrandMesh::new();
    let radius = Radius::Uniform(a.radius);
    if a.quad_strip {
        quad_strip::quad_strip_into(strands.points(), p, radius, a.view_dir.normalize(), &mut mesh)?;
    } else {
        prism::prismatize_into(strands.points(), p, radius, &PrismConfig { sides: a.sides, center }, &mut mesh)?;
    }
    write(&a, &mesh, &kept)?;
    let what = if a.quad_strip { "quad strips".to_string() } else { format!("prisms (K = {})", a.sides) };
    println!(
        "{}: {} strands × {} points → {what}: {} vertices, {} faces ({} / {} per strand), centre {:.4},{:.4},{:.4}",
        a.output.display(),
        mesh.num_strands(),
        p,
        mesh.positions().len(),
        mesh.faces().len(),
        mesh.vertices_per_strand(),
        mesh.faces_per_strand(),
        center.x,
        center.y,
        center.z
    );
    if kept.len() < input.num_strands() {
        println!("skipped {} strands with fewer than two points", input.num_strands() - kept.len());
    }
    Ok(())
}

fn write(a: &Args, mesh: &StrandMesh, kept: &[usize]) -> anyhow::Result<()> {
    // Attributes as f32, exact for indices below 2^24 (16.7M strands or points).
    let strand_id: Vec<f32> = mesh.strand_ids().iter().map(|&s| kept[s as usize] as f32).collect();
    let point_index: Vec<f32> = mesh.point_indices().iter().map(|&j| j as f32).collect();
    let extras = MeshExtras {
        normals: Some(mesh.normals()),
        attributes: vec![
            VertexAttribute { name: "strand_id", values: &strand_id },
            VertexAttribute { name: "point_index", values: &point_index },
        ],
        ..Default::default()
    };
    let tri = mesh.to_trimesh();
    strandhead_io::write_mesh(&a.output, &tri, &extras).with_context(|| format!("writing {}", a.output.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec3_parsing() {
        assert_eq!(parse_vec3("1,-2.5, 3").unwrap(), Vec3::new(1.0, -2.5, 3.0));
        assert!(parse_vec3("1,2").unwrap_err().contains("three"));
        assert!(parse_vec3("1,x,3").unwrap_err().contains("\"x\""));
        assert!(parse_vec3("1,inf,3").is_err());
    }

    fn args(input: PathBuf, output: PathBuf) -> Args {
        Args {
            input,
            output,
            sides: 4,
            radius: 0.001,
            center: None,
            quad_strip: false,
            view_dir: Vec3::NEG_Z,
            points: None,
        }
    }

    #[test]
    fn writes_prisms_for_ragged_input_and_keeps_strand_ids() {
        let dir = std::env::temp_dir().join(format!("strandhead-prism-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = strandhead_geom::StrandSet::new();
        s.push_strand(&[Vec3::new(0.0, 1.8, 0.0), Vec3::new(0.0, 1.7, 0.05), Vec3::new(0.0, 1.6, 0.06)]);
        s.push_strand(&[Vec3::new(0.1, 1.8, 0.0)]); // an empty root
        s.push_strand(&[Vec3::new(0.1, 1.8, 0.0), Vec3::new(0.12, 1.7, 0.0)]);
        let input = dir.join("in.data");
        strandhead_io::write_strands(&input, &s).unwrap();
        let out = dir.join("out.ply");
        run(args(input.clone(), out.clone())).unwrap();
        let back = strandhead_io::read_mesh(&out).unwrap();
        // Two strands resampled to 3 points: 2 × (3·4 + 2) vertices, 2 × (2·2·4 + 2·4) faces.
        assert_eq!(back.mesh.positions.len(), 28);
        assert_eq!(back.mesh.faces.len(), 48);
        assert!(back.mesh.is_closed_consistent() && back.mesh.signed_volume() > 0.0);
        let ids = &back.attributes.iter().find(|(n, _)| n == "strand_id").unwrap().1;
        assert_eq!((ids[0], ids[27]), (0.0, 2.0));

        let strip = dir.join("strip.obj");
        run(Args { quad_strip: true, ..args(input.clone(), strip.clone()) }).unwrap();
        assert_eq!(strandhead_io::read_mesh(&strip).unwrap().mesh.faces.len(), 8);

        let bad = run(Args { sides: 1, ..args(input.clone(), out.clone()) });
        assert!(bad.unwrap_err().to_string().contains("--sides"));
        let missing = run(args(dir.join("missing.data"), out.clone())).unwrap_err();
        assert!(format!("{missing:#}").contains("missing.data"));
        let wrong_ext = run(args(input, dir.join("out.stl"))).unwrap_err();
        assert!(format!("{wrong_ext:#}").contains("out.stl"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
