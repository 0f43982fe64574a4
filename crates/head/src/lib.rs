//! strandhead-head: the parametric bald head that hair grows from and collides with.
//! It owns the MakeHuman/MPFB2 assets (fetching them into a cache), MakeHuman's morph
//! target blending, the extraction of a closed head-and-neck surface with separate
//! eyeballs, the regions (scalp with its UV chart and root frames, face, ears), the face
//! volume used by L_face, and the exact and gridded SDFs of head and face volume.
//!
//! It must not know about strands, hair styles, prompts as text (it reads a
//! [`HeadSpec`]), file formats or rendering.
//!
//! Conventions: metres, y up, +z forward, x to the avatar's left, feet on y = 0. The
//! scalp chart is documented in [`scalp`]: u from the right ear to the left ear, v from
//! the nape to the forehead.
//!
//! ```no_run
//! use strandhead_head::{Assets, Head};
//! use strandhead_spec::head_words::HeadSpec;
//! let assets = Assets::locate_or_fetch(None)?;
//! let head = Head::build(&HeadSpec::default(), &assets)?;
//! let root = head.scalp.locate(glam::Vec2::new(0.5, 0.5)).unwrap(); // the crown area
//! assert!(head.sdf.value(root.position + root.normal * 0.01) > 0.0);
//! # Ok::<(), strandhead_head::HeadError>(())
//! ```

pub mod assets;
mod blend;
mod error;
pub mod face_volume;
pub mod flame;
pub mod mhdata;
pub mod npz;
pub mod regions;
pub mod scalp;
pub mod sdf_grid;
mod topo;

pub use assets::Assets;
pub use blend::{anchors, target_weights};
pub use error::HeadError;
pub use flame::FlameOptions;
pub use regions::{Landmarks, Region};
pub use scalp::{Scalp, ScalpPoint};
pub use strandhead_geom::sdf::{MeshSdf, SdfGrid};

use glam::Vec3;
use rayon::prelude::*;
use std::sync::Arc;
use strandhead_geom::TriMesh;
use strandhead_spec::head_words::HeadSpec;

/// Base-mesh height (decimetres, before lifting) below which the body is cut off: a
/// little above the base of the neck (MakeHuman's neck joint is at 5.89 dm), so the
/// head keeps a neck for long hair to rest against.
pub const NECK_CUT_DM: f32 = 5.95;
/// Nodes along the longest axis of the head SDF grid.
pub const SDF_RESOLUTION: usize = 128;
/// Nodes along the longest axis of the face-volume SDF grid (its box is smaller: 1.75 mm
/// cells at 128).
pub const FACE_SDF_RESOLUTION: usize = 128;
/// Margin of the head SDF grid around the head's box (m).
pub const SDF_MARGIN: f32 = 0.05;
/// How far in front of the face's most forward point the face volume reaches (m).
pub const FACE_VOLUME_DEPTH: f32 = 0.06;

/// A built head: geometry, regions, chart and SDFs.
#[derive(Clone, Debug)]
pub struct Head {
    /// Closed, consistently wound head + neck (neck capped), metres.
    pub mesh: TriMesh,
    /// Eyeballs (left, right), separate parts.
    pub eyes: Vec<TriMesh>,
    pub scalp: Scalp,
    /// Negative inside the face volume (face region extruded forward).
    pub face_sdf: SdfGrid,
    /// Negative inside the head.
    pub sdf: SdfGrid,
    /// Skin colour, sRGB 0..1.
    pub skin_srgb: [f32; 3],
    /// Exact SDF of [`mesh`](Self::mesh).
    pub exact_sdf: MeshSdf,
    /// The closed face-volume mesh behind [`face_sdf`](Self::face_sdf).
    pub face_volume: TriMesh,
    /// Region of every head-mesh vertex.
    pub regions: Vec<Region>,
    /// Unit outward vertex normals of the head mesh.
    pub normals: Vec<Vec3>,
    pub landmarks: Landmarks,
    /// The spec the head was built from.
    pub spec: HeadSpec,
    /// Target files (relative to `targets/`) and weights that were applied, sorted.
    pub target_weights: Vec<(String, f32)>,
    /// Index of the first neck-cap triangle in `mesh.faces` (the cap runs to the end).
    pub neck_cap_start: usize,
}

/// The part of the base mesh that is the same for every head: which faces make the head,
/// how quads are split, where the ears and eyes are.
struct Topology {
    /// Base-mesh vertex index of every head vertex (ascending).
    head_vertices: Vec<u32>,
    /// Head triangles in head-vertex indices (without the cap).
    triangles: Vec<[u32; 3]>,
    /// Base-mesh vertex indices of the left and right eyeballs, and their triangles in
    /// those local indices.
    eyes: [(Vec<u32>, Vec<[u32; 3]>); 2],
    /// Head-vertex indices of the left and right ear.
    ears: [Vec<u32>; 2],
    /// Base-mesh vertices whose minimum y defines the floor (the soles).
    soles: Vec<u32>,
}

fn split_quad(f: &[u32], base: &[Vec3], out: &mut Vec<[u32; 3]>) {
    if f.len() == 4 {
        // Split along the shorter diagonal of the *base* mesh, so every head shares one
        // triangulation.
        let d02 = base[f[0] as usize].distance_squared(base[f[2] as usize]);
        let d13 = base[f[1] as usize].distance_squared(base[f[3] as usize]);
        if d02 <= d13 {
            out.push([f[0], f[1], f[2]]);
            out.push([f[0], f[2], f[3]]);
        } else {
            out.push([f[0], f[1], f[3]]);
            out.push([f[1], f[2], f[3]]);
        }
    } else {
        for k in 1..f.len() - 1 {
            out.push([f[0], f[k], f[k + 1]]);
        }
    }
}

fn compact(tris: &[[u32; 3]]) -> (Vec<u32>, Vec<[u32; 3]>) {
    let mut verts: Vec<u32> = tris.iter().flatten().copied().collect();
    verts.sort_unstable();
    verts.dedup();
    let local = |v: u32| verts.binary_search(&v).map(|i| i as u32).unwrap_or(0);
    let faces = tris.iter().map(|t| t.map(local)).collect();
    (verts, faces)
}

fn topology(assets: &Assets, base: &mhdata::BaseMesh) -> Result<Topology, HeadError> {
    let bp = &base.positions;
    let mut head_tris = Vec::new();
    for f in base.group_faces("body") {
        if f.iter().all(|&v| bp[v as usize].y > NECK_CUT_DM) {
            split_quad(f, bp, &mut head_tris);
        }
    }
    if head_tris.is_empty() {
        return Err(HeadError::Mesh("no body faces above the neck cut in base.obj".into()));
    }
    let (head_vertices, triangles) = compact(&head_tris);
    let eye = |name: &str| -> Result<(Vec<u32>, Vec<[u32; 3]>), HeadError> {
        let mut t = Vec::new();
        for f in base.group_faces(name) {
            split_quad(f, bp, &mut t);
        }
        if t.is_empty() {
            return Err(HeadError::Mesh(format!("base.obj has no `{name}` group")));
        }
        Ok(compact(&t))
    };
    let eyes = [eye("helper-l-eye")?, eye("helper-r-eye")?];
    let ear = |side: &str| -> Result<Vec<u32>, HeadError> {
        let path = assets.path(&format!("targets/ears/{side}-ear-trans-forward.target.gz"));
        let t = mhdata::target(&path, bp.len())?;
        let max = t.deltas.iter().map(|d| d.length()).fold(0.0, f32::max);
        let mut v: Vec<u32> = t
            .indices
            .iter()
            .zip(&t.deltas)
            // The translation target moves the ear rigidly and fades out over the side
            // of the head: the ear proper is where it moves at least 60 % of its most.
            .filter(|(_, d)| d.length() > 0.6 * max)
            .filter_map(|(&i, _)| head_vertices.binary_search(&i).ok().map(|k| k as u32))
            .collect();
        v.sort_unstable();
        v.dedup();
        if v.len() < 20 {
            return Err(HeadError::Mesh(format!("{}: too few ear vertices on the head", path.display())));
        }
        Ok(v)
    };
    let ears = [ear("l")?, ear("r")?];
    let mut body: Vec<u32> = base.group_faces("body").iter().flat_map(|f| f.iter().copied()).collect();
    body.sort_unstable();
    body.dedup();
    body.sort_by(|&a, &b| bp[a as usize].y.total_cmp(&bp[b as usize].y).then(a.cmp(&b)));
    body.truncate(200);
    Ok(Topology { head_vertices, triangles, eyes, ears, soles: body })
}

/// Skin colour (sRGB) from ethnicity weights and a tone shift, blended in linear light.
pub fn skin_color(spec: &HeadSpec) -> [f32; 3] {
    if let Some(c) = spec.skin_srgb {
        return c;
    }
    // Typical skin reflectances (sRGB) for MakeHuman's three ethnic skin presets.
    const AFRICAN: [f32; 3] = [0.36, 0.22, 0.15];
    const ASIAN: [f32; 3] = [0.90, 0.73, 0.58];
    const CAUCASIAN: [f32; 3] = [0.93, 0.76, 0.66];
    let to_lin = |c: f32| if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
    let to_srgb = |c: f32| if c <= 0.0031308 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    let sum = (spec.african + spec.asian + spec.caucasian).max(1e-6);
    let w = [spec.african / sum, spec.asian / sum, spec.caucasian / sum];
    let mut out = [0f32; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let lin = w[0] * to_lin(AFRICAN[c]) + w[1] * to_lin(ASIAN[c]) + w[2] * to_lin(CAUCASIAN[c]);
        // Tone: ±1 scales reflectance by 2^(±1), then clamps.
        let lin = (lin * 2f32.powf(spec.skin_tone)).clamp(0.0, 1.0);
        *o = to_srgb(lin);
    }
    out
}

/// Grid options of the head SDF: 5 cm margin, full-resolution distances to 2 cm from the
/// surface (hair layers and collision pushes stay within about 2.5 cm).
pub fn head_grid_options(resolution: usize) -> sdf_grid::GridOptions {
    sdf_grid::GridOptions { resolution, margin: SDF_MARGIN, propagate: 0.02, ..Default::default() }
}

/// Margin of the face-volume SDF grid around the face volume's box (m).
pub const FACE_SDF_MARGIN: f32 = 0.03;

/// Grid options of the face-volume SDF: 3 cm margin, full-resolution distances to 1.5 cm
/// (the face push only needs the distance a few millimetres out).
pub fn face_grid_options(resolution: usize) -> sdf_grid::GridOptions {
    sdf_grid::GridOptions {
        resolution,
        margin: FACE_SDF_MARGIN,
        propagate: 0.015,
        // Already within 1 mm of exact near the surface without bricks (docs/HEAD.md).
        brick_factor: 0,
        ..Default::default()
    }
}

/// Knobs of [`Head::build_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildOptions {
    /// Nodes along the longest axis of the head SDF grid.
    pub sdf_resolution: usize,
    /// Nodes along the longest axis of the face-volume SDF grid.
    pub face_sdf_resolution: usize,
}

impl BuildOptions {
    /// Both grids with `resolution` nodes along their longest axes (coarse grids for
    /// previews and tests that do not need millimetre accuracy).
    pub fn with_sdf_resolution(resolution: usize) -> BuildOptions {
        BuildOptions { sdf_resolution: resolution, face_sdf_resolution: resolution }
    }
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions { sdf_resolution: SDF_RESOLUTION, face_sdf_resolution: FACE_SDF_RESOLUTION }
    }
}

impl Head {
    /// Builds the head for `spec` from the MakeHuman assets. Same spec ⇒ identical mesh.
    pub fn build(spec: &HeadSpec, assets: &Assets) -> Result<Head, HeadError> {
        Head::build_with(spec, assets, &BuildOptions::default())
    }

    /// [`build`](Self::build) with explicit options (coarser SDF grids build faster,
    /// for previews and tests that do not need mm accuracy).
    pub fn build_with(spec: &HeadSpec, assets: &Assets, opts: &BuildOptions) -> Result<Head, HeadError> {
        let timing = std::env::var_os("STRANDHEAD_TIMING").is_some();
        let t0 = std::time::Instant::now();
        let lap = |what: &str| {
            if timing {
                eprintln!("head build: {what} at {:.3} s", t0.elapsed().as_secs_f64());
            }
        };
        let base = mhdata::base_mesh(&assets.path(assets::BASE_MESH))?;
        let catalog = mhdata::modifier_catalog(&assets.path("targets/target.json"))?;
        let weights = blend::target_weights(spec, &catalog)?;
        let topo = topology(assets, &base)?;
        lap("topology");
        let nverts = base.positions.len();
        let targets: Vec<Arc<mhdata::Target>> = weights
            .par_iter()
            .map(|(name, _)| {
                let path = assets.path(&format!("targets/{name}.target.gz"));
                if !path.is_file() {
                    return Err(HeadError::Assets(format!("missing target file {}", path.display())));
                }
                mhdata::target(&path, nverts)
            })
            .collect::<Result<_, _>>()?;
        lap("targets loaded");
        // Morph (decimetres), in the sorted order of `weights`, so the float sums are
        // the same on every run.
        let mut pos = base.positions.clone();
        for (t, (_, w)) in targets.iter().zip(&weights) {
            for (&i, d) in t.indices.iter().zip(&t.deltas) {
                pos[i as usize] += *d * *w;
            }
        }
        // Metres, feet on the floor.
        let floor = topo.soles.iter().map(|&v| pos[v as usize].y).fold(f32::INFINITY, f32::min) * 0.1;
        let to_m = |p: Vec3| Vec3::new(p.x * 0.1, p.y * 0.1 - floor, p.z * 0.1);

        let mut positions: Vec<Vec3> = topo.head_vertices.iter().map(|&v| to_m(pos[v as usize])).collect();
        let mut faces = topo.triangles.clone();
        let loops =
            topo::boundary_loops(&faces).ok_or_else(|| HeadError::Mesh("head cut has a pinched boundary".into()))?;
        if loops.len() != 1 {
            return Err(HeadError::Mesh(format!("head cut has {} openings, expected the neck only", loops.len())));
        }
        let neck_cap_start = faces.len();
        let lp = &loops[0];
        let centre = lp.iter().map(|&v| positions[v as usize]).sum::<Vec3>() / lp.len() as f32;
        let c = positions.len() as u32;
        positions.push(centre);
        for k in 0..lp.len() {
            let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
            // Boundary edge a → b belongs to a face; the cap traverses it b → a.
            faces.push([b, a, c]);
        }
        let mesh = TriMesh::new(positions, faces);
        let eyes: Vec<TriMesh> = topo
            .eyes
            .iter()
            .map(|(verts, tris)| TriMesh::new(verts.iter().map(|&v| to_m(pos[v as usize])).collect(), tris.clone()))
            .collect();
        lap("mesh closed");
        assemble(
            Parts {
                mesh,
                eyes,
                ears: topo.ears.clone(),
                neck_centre: c,
                neck_cap_start,
                scalp_mask: None,
                spec: spec.clone(),
                target_weights: weights,
            },
            opts,
            &lap,
        )
    }

    /// Centre of the bald head's bounding box (the prismatisation reference point).
    pub fn center(&self) -> Vec3 {
        let (lo, hi) = self.mesh.bounds().unwrap_or_default();
        0.5 * (lo + hi)
    }

    /// Axis-aligned bounds of the head mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.mesh.bounds().unwrap_or_default()
    }

    /// Eyeball centres (left, right).
    pub fn eye_centers(&self) -> [Vec3; 2] {
        [self.landmarks.eye_left, self.landmarks.eye_right]
    }

    /// Head-mesh faces whose three vertices are in `region`.
    pub fn region_faces(&self, region: Region) -> Vec<[u32; 3]> {
        self.mesh.faces.iter().filter(|f| f.iter().all(|&v| self.regions[v as usize] == region)).copied().collect()
    }
}

/// The build-phase timer (`STRANDHEAD_TIMING=1` prints each phase to stderr).
fn lap_fn() -> impl Fn(&str) {
    let timing = std::env::var_os("STRANDHEAD_TIMING").is_some();
    let t0 = std::time::Instant::now();
    move |what: &str| {
        if timing {
            eprintln!("head build: {what} at {:.3} s", t0.elapsed().as_secs_f64());
        }
    }
}

/// What a head model hands to [`assemble`]: a closed mesh with its parts.
struct Parts {
    /// Closed, consistently wound head (neck capped), metres, in our frame.
    mesh: TriMesh,
    /// Eyeballs, left (+x) first.
    eyes: Vec<TriMesh>,
    /// Head-vertex indices of the left and right ear.
    ears: [Vec<u32>; 2],
    /// The neck cap's centre vertex.
    neck_centre: u32,
    /// First neck-cap triangle (the cap runs to the end of `mesh.faces`).
    neck_cap_start: usize,
    /// Per head vertex: where hair grows, when the model says so itself.
    scalp_mask: Option<Vec<bool>>,
    spec: HeadSpec,
    target_weights: Vec<(String, f32)>,
}

/// Regions, scalp chart, face volume and SDFs of a closed head: the part every head model
/// shares.
fn assemble(parts: Parts, opts: &BuildOptions, lap: &dyn Fn(&str)) -> Result<Head, HeadError> {
    let Parts { mesh, eyes, ears, neck_centre: c, neck_cap_start, scalp_mask, spec, target_weights: weights } = parts;
    if !mesh.is_closed_consistent() {
        return Err(HeadError::Mesh("head surface is not closed and consistently wound".into()));
    }
    if mesh.signed_volume() <= 0.0 {
        return Err(HeadError::Mesh("head surface faces inward".into()));
    }
    let normals = mesh.vertex_normals();
    let centroid = |m: &TriMesh| m.positions.iter().sum::<Vec3>() / m.positions.len() as f32;
    let lm = regions::landmarks(&mesh.positions, centroid(&eyes[0]), centroid(&eyes[1]), &ears[0], &ears[1])
        .ok_or_else(|| HeadError::Mesh("could not find the chin or ears".into()))?;
    let mut is_ear = vec![false; mesh.positions.len()];
    for &v in ears.iter().flatten() {
        is_ear[v as usize] = true;
    }
    let mut regions = regions::classify(&mesh.positions, &normals, &is_ear, &lm);
    regions[c as usize] = Region::Neck;

    lap("regions");
    // Scalp: faces with all three vertices on the scalp, made one disc.
    let nb = topo::face_neighbours(&mesh.faces);
    // A model's own scalp mask wins over the anatomical hairline.
    let in_scalp = |v: u32| match &scalp_mask {
        Some(m) => m[v as usize],
        None => regions[v as usize] == Region::Scalp,
    };
    let mut mask: Vec<bool> = mesh.faces.iter().map(|f| f.iter().all(|&v| in_scalp(v))).collect();
    if !topo::make_disc(&mesh.faces, &nb, &mut mask) {
        return Err(HeadError::Mesh("scalp region is not a disc".into()));
    }
    let scalp_tris: Vec<[u32; 3]> = (0..mesh.faces.len()).filter(|&f| mask[f]).map(|f| mesh.faces[f]).collect();
    // Regions follow the cleaned patch exactly.
    for r in regions.iter_mut().filter(|r| **r == Region::Scalp) {
        *r = Region::Skin;
    }
    for t in &scalp_tris {
        for &v in t {
            regions[v as usize] = Region::Scalp;
        }
    }
    let (scalp_head_vertex, scalp_faces) = compact(&scalp_tris);
    let scalp_mesh = TriMesh::new(scalp_head_vertex.iter().map(|&v| mesh.positions[v as usize]).collect(), scalp_faces);
    let scalp_normals = scalp_head_vertex.iter().map(|&v| normals[v as usize]).collect();
    let scalp = Scalp::new(scalp_mesh, scalp_head_vertex, scalp_normals)
        .map_err(|e| HeadError::Mesh(format!("scalp chart: {}", e.0)))?;

    lap("scalp chart");
    // Face volume from the face triangles (front-facing ones) and the eyeballs.
    let mut face_tris: Vec<[Vec3; 3]> = mesh
        .faces
        .iter()
        .filter(|f| f.iter().all(|&v| regions[v as usize] == Region::Face))
        .map(|f| f.map(|v| mesh.positions[v as usize]))
        .collect();
    for e in &eyes {
        face_tris.extend(e.faces.iter().map(|f| f.map(|v| e.positions[v as usize])));
    }
    let face_volume = face_volume::build(&face_tris, 0.0025, FACE_VOLUME_DEPTH)
        .ok_or_else(|| HeadError::Mesh("face region is empty".into()))?;
    if !face_volume.is_closed_consistent() {
        return Err(HeadError::Mesh("face volume is not closed".into()));
    }

    lap("face volume");
    let exact_sdf = MeshSdf::try_new(&mesh).map_err(|e| HeadError::Mesh(e.to_string()))?;
    let (sdf, face_sdf) = rayon::join(
        || sdf_grid::from_mesh(&mesh, &head_grid_options(opts.sdf_resolution)),
        || sdf_grid::from_mesh(&face_volume, &face_grid_options(opts.face_sdf_resolution)),
    );
    let sdf = sdf.map_err(|e| HeadError::Mesh(format!("head SDF grid: {e}")))?;
    let face_sdf = face_sdf.map_err(|e| HeadError::Mesh(format!("face-volume SDF grid: {e}")))?;
    lap("sdf grids");
    Ok(Head {
        mesh,
        eyes,
        scalp,
        face_sdf,
        sdf,
        skin_srgb: skin_color(&spec),
        exact_sdf,
        face_volume,
        regions,
        normals,
        landmarks: lm,
        spec,
        target_weights: weights,
        neck_cap_start,
    })
}
