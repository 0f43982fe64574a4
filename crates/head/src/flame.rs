//! A user's FLAME head model (converted to `.npz`) as a [`Head`](crate::Head): the same
//! regions, scalp chart, face volume and SDFs as the MakeHuman head.
//!
//! **Keys** (see [`crate::npz`] for the dtypes read):
//! - `v_template` (N, 3) float: the template vertices, metres;
//! - `f` or `faces` (F, 3) integer: triangles, counter-clockwise seen from outside;
//! - optional `shapedirs` (N, 3, K) float and `betas` (K′ ≤ K): shape blend, v = v_template +
//!   Σₖ shapedirs[:, :, k] · betas[k] (betas from [`FlameOptions::betas`] win over the file's);
//! - `scalp_mask` (N,) numeric or boolean (non-zero = hair grows there), or `scalp_vertices`
//!   (M,) integer indices: required, FLAME has no hairline of its own;
//! - optional `ear_mask` (N,) or `ear_vertices` (M,): the ears; without them the ears are
//!   the most lateral non-scalp vertices at eye-to-jaw height on each side.
//!
//! **Parts.** The largest connected component is the head; the two next largest (at least
//! 8 triangles each) are the eyeballs, the one with the larger x the left eye. Every boundary
//! loop of the head (the neck, and FLAME's eye and mouth openings) is closed by a fan to its
//! centroid; the lowest loop is the neck cap, placed last as in the MakeHuman head.
//!
//! **Frame.** FLAME uses our axes and units (metres, y up, +z forward) with the head near the
//! origin, so the model is only translated: the midpoint of its eyeball centres goes to
//! [`EYE_MIDPOINT`], where the default MakeHuman adult's eyes are (a standing body's head
//! height), so cameras, styles and scene scales fit both models.

use crate::npz::{NpyArray, Npz};
use crate::{assemble, lap_fn, topo, BuildOptions, Head, HeadError, Parts};
use glam::Vec3;
use std::path::Path;
use strandhead_geom::TriMesh;
use strandhead_spec::head_words::HeadSpec;

/// Where a FLAME model's eye midpoint is placed: the default MakeHuman adult's (metres).
pub const EYE_MIDPOINT: Vec3 = Vec3::new(0.0, 1.5534, 0.1181);

/// Knobs of [`Head::from_flame_npz`].
#[derive(Clone, Debug, Default)]
pub struct FlameOptions {
    /// Skin colour and the spec recorded on the head (shape words do not apply to FLAME).
    pub spec: HeadSpec,
    /// Shape coefficients; override the file's `betas`.
    pub betas: Option<Vec<f32>>,
    pub build: BuildOptions,
}

fn model_err(path: &Path, msg: impl Into<String>) -> HeadError {
    HeadError::Model { path: path.to_path_buf(), msg: msg.into() }
}

/// A per-vertex mask from `mask_key` (N,) or an index list under `list_key`.
fn vertex_mask(z: &Npz, mask_key: &str, list_key: &str, n: usize) -> Result<Option<Vec<bool>>, HeadError> {
    let bad = |key: &str, msg: String| model_err(&z.path, format!("key '{key}': {msg}"));
    if let Some(a) = z.get(mask_key) {
        if a.shape != [n] {
            return Err(bad(mask_key, format!("shape {:?}, expected ({n},), one value per vertex", a.shape)));
        }
        return Ok(Some(a.to_f32().iter().map(|&x| x != 0.0).collect()));
    }
    if let Some(a) = z.get(list_key) {
        if a.shape.len() != 1 {
            return Err(bad(list_key, format!("shape {:?}, expected a list of vertex indices", a.shape)));
        }
        let idx = a.to_u32().ok_or_else(|| bad(list_key, "values must be non-negative integers".into()))?;
        let mut m = vec![false; n];
        for &i in &idx {
            *m.get_mut(i as usize).ok_or_else(|| bad(list_key, format!("vertex {i} out of range ({n} vertices)")))? =
                true;
        }
        return Ok(Some(m));
    }
    Ok(None)
}

/// Connected components of the faces (by shared vertices): component id per face, and the
/// components sorted by size (largest first, ties by first face).
fn components(nv: usize, faces: &[[u32; 3]]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut parent: Vec<usize> = (0..nv).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for f in faces {
        for &v in &f[1..] {
            let (a, b) = (find(&mut parent, f[0] as usize), find(&mut parent, v as usize));
            // The smaller index becomes the root, so the result does not depend on order.
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut root_of_face: Vec<usize> = faces.iter().map(|f| find(&mut parent, f[0] as usize)).collect();
    let mut roots: Vec<usize> = root_of_face.clone();
    roots.sort_unstable();
    roots.dedup();
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); roots.len()];
    for (fi, r) in root_of_face.iter_mut().enumerate() {
        let g = roots.binary_search(r).unwrap_or(0);
        *r = g;
        groups[g].push(fi);
    }
    let mut order: Vec<usize> = (0..groups.len()).collect();
    order.sort_by(|&a, &b| groups[b].len().cmp(&groups[a].len()).then(groups[a][0].cmp(&groups[b][0])));
    let sorted = order.iter().map(|&g| groups[g].clone()).collect();
    (root_of_face, sorted)
}

impl Head {
    /// Builds a head from a FLAME model converted to `.npz` (keys and frame: see
    /// [`crate::flame`]). Errors name the file and the key at fault.
    pub fn from_flame_npz(path: &Path, opts: &FlameOptions) -> Result<Head, HeadError> {
        let lap = lap_fn();
        let z = Npz::open(path)?;
        let (vkey, va) = z.require(&["v_template"])?;
        let mut verts = z.rows_f32::<3>(vkey, va)?;
        let n = verts.len();
        if n < 4 {
            return Err(model_err(path, format!("key 'v_template': {n} vertices is not a head")));
        }
        let (fkey, fa) = z.require(&["f", "faces"])?;
        let faces = z.rows_u32::<3>(fkey, fa)?;
        if let Some(bad) = faces.iter().flatten().find(|&&i| i as usize >= n) {
            return Err(model_err(path, format!("key '{fkey}': vertex index {bad} out of range ({n} vertices)")));
        }
        if faces.is_empty() {
            return Err(model_err(path, format!("key '{fkey}': no triangles")));
        }
        // Shape blend.
        let betas: Option<Vec<f32>> = match (&opts.betas, z.get("betas")) {
            (Some(b), _) => Some(b.clone()),
            (None, Some(a)) => Some(a.to_f32()),
            (None, None) => None,
        };
        if let Some(betas) = betas.filter(|b| !b.is_empty()) {
            let sd: &NpyArray = z.get("shapedirs").ok_or_else(|| {
                model_err(path, "betas are given but the archive has no 'shapedirs' to apply them with")
            })?;
            if sd.shape.len() != 3 || sd.shape[0] != n || sd.shape[1] != 3 {
                return Err(model_err(path, format!("key 'shapedirs': shape {:?}, expected ({n}, 3, K)", sd.shape)));
            }
            let k = sd.shape[2];
            if betas.len() > k {
                return Err(model_err(path, format!("{} betas but 'shapedirs' has only {k} components", betas.len())));
            }
            if let Some(i) = betas.iter().position(|b| !b.is_finite()) {
                return Err(model_err(path, format!("beta {i} is not finite")));
            }
            let dirs = sd.to_f32();
            for (v, p) in verts.iter_mut().enumerate() {
                for (c, x) in p.iter_mut().enumerate() {
                    let row = &dirs[(v * 3 + c) * k..(v * 3 + c) * k + betas.len()];
                    *x += row.iter().zip(&betas).map(|(d, b)| d * b).sum::<f32>();
                }
            }
            if verts.iter().flatten().any(|x| !x.is_finite()) {
                return Err(model_err(path, "the shape blend gives non-finite vertices"));
            }
        }
        let scalp_mask = vertex_mask(&z, "scalp_mask", "scalp_vertices", n)?.ok_or_else(|| {
            model_err(path, "no 'scalp_mask' (one value per vertex, non-zero = scalp) or 'scalp_vertices' array")
        })?;
        let ear_mask = vertex_mask(&z, "ear_mask", "ear_vertices", n)?;

        // Parts: head = largest component, eyes = the next two.
        let (_, comps) = components(n, &faces);
        let part_faces = |c: &[usize]| c.iter().map(|&f| faces[f]).collect::<Vec<_>>();
        let head_tris = part_faces(&comps[0]);
        let eye_comps: Vec<&Vec<usize>> = comps[1..].iter().filter(|c| c.len() >= 8).take(2).collect();
        if eye_comps.len() < 2 {
            return Err(model_err(
                path,
                format!(
                    "expected the head and two eyeballs as separate parts, found {} part(s) of 8+ triangles",
                    1 + eye_comps.len()
                ),
            ));
        }
        let to_vec = |p: [f32; 3]| Vec3::from_array(p);
        let mut eyes: Vec<TriMesh> = eye_comps
            .iter()
            .map(|c| {
                let (vs, fs) = crate::compact(&part_faces(c));
                TriMesh::new(vs.iter().map(|&v| to_vec(verts[v as usize])).collect(), fs)
            })
            .collect();
        let centroid = |m: &TriMesh| m.positions.iter().sum::<Vec3>() / m.positions.len() as f32;
        eyes.sort_by(|a, b| centroid(b).x.total_cmp(&centroid(a).x));
        let shift = EYE_MIDPOINT - 0.5 * (centroid(&eyes[0]) + centroid(&eyes[1]));
        for e in &mut eyes {
            e.positions.iter_mut().for_each(|p| *p += shift);
        }

        let (head_vertex, mut tris) = crate::compact(&head_tris);
        let mut positions: Vec<Vec3> = head_vertex.iter().map(|&v| to_vec(verts[v as usize]) + shift).collect();
        let (lo, hi) = TriMesh::new(positions.clone(), Vec::new()).bounds().unwrap_or_default();
        let span = (hi - lo).max_element();
        if !(0.08..=0.6).contains(&span) {
            return Err(model_err(
                path,
                format!("key 'v_template': the head spans {span:.3} m; a FLAME head in metres spans 0.15–0.35 m"),
            ));
        }
        // Close every opening; the lowest (the neck) last.
        let mut loops = topo::boundary_loops(&tris)
            .ok_or_else(|| model_err(path, "the head surface has a pinched boundary (a vertex on two openings)"))?;
        if loops.is_empty() {
            return Err(model_err(path, "the head surface has no neck opening"));
        }
        let loop_y = |l: &Vec<u32>| l.iter().map(|&v| positions[v as usize].y).sum::<f32>() / l.len() as f32;
        loops.sort_by(|a, b| loop_y(b).total_cmp(&loop_y(a)).then(a[0].cmp(&b[0])));
        let mut neck_cap_start = tris.len();
        let mut neck_centre = 0;
        for (li, lp) in loops.iter().enumerate() {
            if li + 1 == loops.len() {
                neck_cap_start = tris.len();
            }
            let centre = lp.iter().map(|&v| positions[v as usize]).sum::<Vec3>() / lp.len() as f32;
            let c = positions.len() as u32;
            positions.push(centre);
            for k in 0..lp.len() {
                let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
                tris.push([b, a, c]);
            }
            neck_centre = c;
        }
        let mut scalp: Vec<bool> = head_vertex.iter().map(|&v| scalp_mask[v as usize]).collect();
        scalp.resize(positions.len(), false);
        if !scalp.iter().any(|&s| s) {
            return Err(model_err(path, "the scalp mask marks no vertex of the head"));
        }
        let mesh = TriMesh::new(positions, tris);
        let ears = match ear_mask {
            Some(m) => {
                let side = |left: bool| -> Vec<u32> {
                    (0..head_vertex.len() as u32)
                        .filter(|&v| {
                            m[head_vertex[v as usize] as usize] && (mesh.positions[v as usize].x > 0.0) == left
                        })
                        .collect()
                };
                [side(true), side(false)]
            }
            None => lateral_ears(&mesh.positions, &scalp, &eyes, head_vertex.len()),
        };
        if ears.iter().any(|e| e.is_empty()) {
            return Err(model_err(path, "could not find both ears (give an 'ear_mask')"));
        }
        lap("flame mesh");
        assemble(
            Parts {
                mesh,
                eyes,
                ears,
                neck_centre,
                neck_cap_start,
                scalp_mask: Some(scalp),
                spec: opts.spec.clone(),
                target_weights: Vec::new(),
            },
            &opts.build,
            &lap,
        )
        .map_err(|e| match e {
            HeadError::Mesh(m) => model_err(path, m),
            other => other,
        })
    }
}

/// The ears when the model does not mark them: on each side, the non-scalp vertices at
/// eye-to-jaw height whose |x| is within 8 mm of that side's largest.
fn lateral_ears(pos: &[Vec3], scalp: &[bool], eyes: &[TriMesh], real: usize) -> [Vec<u32>; 2] {
    let eye_y =
        eyes.iter().map(|e| e.positions.iter().map(|p| p.y).sum::<f32>() / e.positions.len() as f32).sum::<f32>()
            / eyes.len() as f32;
    let band = |p: &Vec3| p.y < eye_y + 0.02 && p.y > eye_y - 0.06;
    let side = |left: bool| -> Vec<u32> {
        let cand: Vec<u32> = (0..real as u32)
            .filter(|&v| !scalp[v as usize] && band(&pos[v as usize]) && (pos[v as usize].x > 0.0) == left)
            .collect();
        let ext = cand.iter().map(|&v| pos[v as usize].x.abs()).fold(0.0, f32::max);
        cand.into_iter().filter(|&v| pos[v as usize].x.abs() > ext - 0.008).collect()
    };
    [side(true), side(false)]
}
