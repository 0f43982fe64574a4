//! Moving a groom to another head: roots re-placed by scalp UV, strands carried in the root
//! frames, then a short optimisation so the hair fits the new skull.

use crate::constrain::{relax, RelaxTargets};
use crate::{EditError, Groom};
use glam::{Vec2, Vec3};
use serde::Serialize;
use strandhead_head::scalp::ScalpPoint;
use strandhead_head::Head;

/// Settings of [`transfer`].
#[derive(Clone, Debug)]
pub struct TransferOptions {
    /// Adam steps of the fitting optimisation (L_colli + L_face + L_ori).
    pub steps: usize,
    /// Initial step size as a fraction of the mean segment length.
    pub lr_per_segment: f64,
    /// The style has a fringe: hair may cover the face volume.
    pub fringe: bool,
}

impl Default for TransferOptions {
    fn default() -> Self {
        TransferOptions { steps: 150, lr_per_segment: 0.05, fringe: false }
    }
}

/// What a transfer did.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TransferReport {
    pub strands: usize,
    /// Roots whose UV fell outside the new scalp chart and were projected instead.
    pub roots_projected: usize,
    /// Points that were inside the new head right after carrying (before the fit).
    pub points_inside_before_fit: usize,
    /// Points the final hard projection moved.
    pub projected_points: usize,
}

fn to_local(f: &ScalpPoint, q: Vec3) -> Vec3 {
    let d = q - f.position;
    Vec3::new(d.dot(f.tangent), d.dot(f.bitangent), d.dot(f.normal))
}

fn from_local(f: &ScalpPoint, l: Vec3) -> Vec3 {
    f.position + f.tangent * l.x + f.bitangent * l.y + f.normal * l.z
}

/// Moves `groom` (grown on `src`) onto `dst`. Strand `i` keeps its scalp UV; every point is
/// expressed in the source root frame [T B N] and rebuilt in the target's frame at the same
/// UV, so parting, flow and curls carry over while the roots land on the new scalp. Then
/// `opts.steps` Adam steps of L_colli + L_face + L_ori (paper weights, roots pinned) fit the
/// hair to the new skull, and a final projection clears what is left inside.
pub fn transfer(
    src: &Head,
    dst: &Head,
    groom: &Groom,
    opts: &TransferOptions,
) -> Result<(Groom, TransferReport), EditError> {
    if groom.root_uv.len() != groom.strands.num_strands() {
        return Err(EditError::Mismatch(format!(
            "{} root UVs for {} strands",
            groom.root_uv.len(),
            groom.strands.num_strands()
        )));
    }
    let mut out = Groom { strands: groom.strands.clone(), root_uv: groom.root_uv.clone(), color: groom.color.clone() };
    let mut projected = 0usize;
    // Where the source skull centre sits relative to the target's, for roots that need a
    // projection instead of a UV lookup.
    let shift = dst.center() - src.center();
    for i in 0..groom.strands.num_strands() {
        let s = groom.strands.strand(i);
        let Some(&root) = s.first() else { continue };
        let uv = groom.root_uv[i];
        let fs = src.scalp.locate(uv).unwrap_or_else(|| src.scalp.project(root));
        let fd = match dst.scalp.locate(uv) {
            Some(f) => f,
            None => {
                projected += 1;
                dst.scalp.project(root + shift)
            }
        };
        // The root too goes through its frame, so it keeps its stand-off from the scalp
        // (`strandhead_hair::roots::ROOT_STANDOFF`).
        let new: Vec<Vec3> = s.iter().map(|&p| from_local(&fd, to_local(&fs, p))).collect();
        out.strands.strand_mut(i).copy_from_slice(&new);
        out.root_uv[i] = fd.uv;
    }
    let inside_before = out
        .strands
        .iter()
        .flat_map(|s| s.iter().skip(1))
        .filter(|p| dst.sdf.value(**p) < strandhead_hair::metrics::INSIDE_HEAD_M)
        .count();
    let all: Vec<usize> = (0..out.strands.num_strands()).filter(|&i| out.strands.strand_len(i) > 0).collect();
    let t = RelaxTargets {
        c_target: None,
        avoid_face: !opts.fringe,
        steps: opts.steps,
        lr_per_segment: opts.lr_per_segment,
        ori_weight: 1e4,
        bbox: None,
    };
    let moved = relax(dst, &mut out.strands, &out.root_uv, &all, &t);
    let report = TransferReport {
        strands: out.strands.num_strands(),
        roots_projected: projected,
        points_inside_before_fit: inside_before,
        projected_points: moved,
    };
    Ok((out, report))
}

/// Root UVs of `strands` on `head` (closest scalp point of each root; (0.5, 0.5) for empty
/// strands).
pub fn root_uvs(head: &Head, strands: &strandhead_geom::StrandSet) -> Vec<Vec2> {
    strands.iter().map(|s| s.first().map_or(Vec2::splat(0.5), |&r| head.scalp.project(r).uv)).collect()
}
