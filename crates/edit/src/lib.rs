//! Strand-level hair editing and hairstyle transfer between heads (issue 9, parts 1–2).
//!
//! Owns: the edit operations on a [`Groom`] (cut, cut at a plane, scale length, curl /
//! straighten by re-optimising curvature with L_cur, recolour, thin, densify, comb), each
//! restricted to a [`Region`] of the scalp and followed by re-enforcing the head-collision
//! and face constraints; and [`transfer`] of a groom onto another head by scalp UV and root
//! frames with a short fitting optimisation. It works on `StrandSet` + `strandhead_head::Head`
//! with the losses of `strandhead-loss`; it must not know about the command line, output
//! folders or file formats.
//!
//! ```no_run
//! # fn demo(head: &strandhead_head::Head, strands: strandhead_geom::StrandSet) -> Result<(), strandhead_edit::EditError> {
//! use strandhead_edit::{apply, Edit, EditOptions, Groom, Op, Region};
//! let mut groom = Groom::new(head, strands, Default::default());
//! let cut = Edit { op: Op::Cut { max_length_m: 0.1 }, region: Region::All };
//! let report = apply(head, &mut groom, &cut, &EditOptions::default())?;
//! assert!(report.mean_length_after_m <= 0.1 + 1e-4);
//! # Ok(()) }
//! ```

mod color;
mod constrain;
mod ops;
mod region;
mod transfer;
mod util;

pub use color::{color_from_hex, parse_color};
pub use constrain::{
    project_out, project_out_within, relax, segment_lengths, settle, settle_within, Clearance, RelaxTargets,
    HEAD_CLEARANCE,
};
pub use ops::{apply, Edit, EditOptions, EditReport, Op, MIN_CUT_M, STRAIGHT_C};
pub use region::{Region, TOP_NORMAL_Y};
pub use transfer::{root_uvs, transfer, TransferOptions, TransferReport};

use glam::{Vec2, Vec3};
use strandhead_geom::StrandSet;
use strandhead_hair::{Guides, Root, StyleParams};
use strandhead_head::Head;
use strandhead_spec::hair_words::{HairColor, HairSpec};

/// Bad edit arguments or inconsistent input.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    #[error("--{op}: {why}")]
    BadArgument { op: String, why: String },
    #[error("colour {0:?}: not a colour word (see `strandhead_spec::hair_words::color_names`) or #RRGGBB")]
    BadColor(String),
    #[error("inconsistent groom: {0}")]
    Mismatch(String),
}

/// Hair being edited: strands (root first) with their roots' scalp UVs and a colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Groom {
    pub strands: StrandSet,
    /// Scalp UV of every strand's root (same order as `strands`).
    pub root_uv: Vec<Vec2>,
    pub color: HairColor,
}

impl Groom {
    /// A groom from strands grown on `head` (root UVs from the closest scalp point).
    pub fn new(head: &Head, strands: StrandSet, color: HairColor) -> Groom {
        let root_uv = root_uvs(head, &strands);
        Groom { strands, root_uv, color }
    }

    /// Indices of the non-empty strands rooted in `region`, ascending.
    pub fn select(&self, head: &Head, region: Region) -> Vec<usize> {
        (0..self.strands.num_strands())
            .filter(|&i| match self.strands.root(i) {
                None => false,
                Some(_) if region == Region::All => true,
                Some(r) => region.contains(head, r, head.scalp.project(r).normal),
            })
            .collect()
    }

    /// Keeps the strands for which `keep(i)` holds (and their UVs).
    pub fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let mut uv = Vec::new();
        let strands = self.strands.filter(|i, _| {
            let k = keep(i);
            if k {
                uv.push(self.root_uv[i]);
            }
            k
        });
        self.strands = strands;
        self.root_uv = uv;
    }

    /// The groom as guide strands for `strandhead_hair::densify` (roots with frames and
    /// hairline distances on `head`, style parameters from `spec`). Strands must all have
    /// the same point count (every edit keeps the count).
    pub fn to_guides(&self, head: &Head, spec: &HairSpec) -> Result<Guides, EditError> {
        if let Some(p) = self.strands.uniform_points().or(if self.strands.is_empty() { Some(0) } else { None }) {
            let _ = p;
        } else {
            return Err(EditError::Mismatch("strands do not all have the same number of points".into()));
        }
        let boundary: Vec<Vec3> = head.scalp.boundary.iter().map(|&v| head.scalp.mesh.positions[v as usize]).collect();
        let roots = (0..self.strands.num_strands())
            .map(|i| {
                let r = self.strands.root(i).unwrap_or(Vec3::ZERO);
                let f = head.scalp.project(r);
                Root {
                    position: r,
                    normal: f.normal,
                    uv: self.root_uv[i],
                    hairline_distance: distance_to_loop(&boundary, r),
                }
            })
            .collect();
        Ok(Guides {
            strands: self.strands.clone(),
            roots,
            clump: vec![0; self.strands.num_strands()],
            params: StyleParams::from_spec(spec),
        })
    }
}

/// Distance from `p` to a closed polyline.
fn distance_to_loop(l: &[Vec3], p: Vec3) -> f32 {
    let n = l.len();
    (0..n)
        .map(|k| {
            let (a, b) = (l[k], l[(k + 1) % n]);
            let ab = b - a;
            let t =
                if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
            p.distance(a + ab * t)
        })
        .fold(f32::INFINITY, f32::min)
}
