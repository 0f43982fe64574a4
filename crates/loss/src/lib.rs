//! The paper's losses on strand points, each with a hand-derived gradient w.r.t. every
//! point, and a point-space Adam with pinned roots.
//!
//! Owns: L_ori (orientation consistency between neighbouring strands), L_cur (mean
//! curvature vs a target), SDF penalties (head collision L_colli, face volume L_face),
//! L_bbox (stay inside a box ~11 % larger than the initial hair) and [`PointAdam`]. Pure
//! geometry on [`StrandSet`] and [`SdfGrid`]: it must not know about heads, hairstyles,
//! prompts, codecs or file formats; callers build SDFs and neighbour pairs.
//!
//! # Calling convention
//! Every loss returns its weighted value and **adds** `weight · ∂L/∂p` into `grad`
//! (`grad.len() == strands.num_points()`, one `Vec3` per point, world metres). Sum the
//! losses you want into one buffer, then hand it to [`PointAdam::step`].
//!
//! ```
//! use glam::Vec3;
//! use strandhead_geom::StrandSet;
//! use strandhead_loss::{l_bbox, l_cur, l_ori, BBox, PointAdam, BBOX_ENLARGE};
//! let mut hair = StrandSet::new();
//! for i in 0..3 {
//!     hair.push_strand_iter((0..20).map(|j| Vec3::new(0.01 * i as f32, -0.01 * j as f32, 0.001 * (j * j) as f32)));
//! }
//! let pairs = [(0, 1), (1, 2)];
//! let bbox = BBox::around(&hair, BBOX_ENLARGE).unwrap();
//! let mut adam = PointAdam::new(hair.num_points(), 1e-4);
//! for _ in 0..10 {
//!     let mut grad = vec![Vec3::ZERO; hair.num_points()];
//!     let _total = l_ori(&hair, &pairs, 1e4, &mut grad)
//!         + l_cur(&hair, 0.05, 1e4, &mut grad)
//!         + l_bbox(&hair, &bbox, 1e3, &mut grad);
//!     adam.step(&mut hair, &grad);
//! }
//! assert!(hair.points().iter().all(|p| p.is_finite()));
//! ```
//!
//! # Normalisation (why the paper's weights balance)
//! The paper's weights are λ_ori = λ_cur = 1e4 and λ_bbox = λ_face = λ_colli = 1e3. We
//! normalise each term the way the paper writes it:
//!
//! * [`l_ori`] is `1 − CS_ori`, a **mean** of `1 − cos` (the exact weights of
//!   `strandhead_geom::stats::cs_ori`, so `l_ori(.., 1.0, ..) == 1 − cs_ori`). Value in
//!   [0, 2]; a well-combed groom sits at 0.01–0.1, i.e. 100–1000 after λ_ori.
//! * [`l_cur`] is `|C_mean − C_target|` with C_mean the **mean** over all curvature values
//!   (the same as `stats::c_mean`). Value ~0.01–0.2, i.e. 100–2000 after λ_cur.
//!   [`l_cur_per_strand`] is the mean of per-strand |C_mean(i) − C_target|, [`l_cur_targets`]
//!   the same with one target per strand.
//! * [`l_sdf_inside`] and [`l_bbox`] are **sums** over (non-root) points of the violation in
//!   metres, as in the supplement (`Σ_p max(0, −s(p))`).
//!
//! Per point this makes the constraints dominate wherever they are active, which is what a
//! hard-ish constraint needs. For N_s = 3000 strands of N_p = 100 points (3·10⁵ points,
//! segments ≈ 3 mm) a point's gradient from λ_ori·L_ori is about λ_ori · (2/3·10⁵) ·
//! (1/3 mm) · θ ≈ 20·θ (θ the angle to its neighbours) and from λ_cur·L_cur about 10,
//! while a point inside the head or face volume feels λ_colli · |∇s| = 1000. Adam makes
//! step sizes scale-free per coordinate, so only these per-point ratios matter: violating
//! points are pushed out at ~lr per step, everything else follows the priors. With means
//! for the penalties instead (÷3·10⁵) the priors would win and hair would stay in the head.
//! The penalty values grow with the number of points; compare them across runs of the same
//! size only (or use [`fraction_inside`] for a size-free number).
//!
//! # Determinism and degenerate input
//! Work is split per strand (rayon); each strand writes only its own gradient slice and
//! returns its partial sum, and the partial sums are added in strand order, so results do
//! not depend on the thread count. Internals run in f64. Empty and single-point strands
//! contribute nothing; zero-length segments have a zero orientation and pass no gradient;
//! no loss returns NaN on finite input.

mod adam;
mod cur;
mod ori;
mod penalty;
mod util;

pub use adam::{AdamError, PointAdam};
pub use cur::{l_cur, l_cur_per_strand, l_cur_targets, strand_c_means, strand_curvature_sum};
pub use ori::l_ori;
pub use penalty::{fraction_inside, l_bbox, l_sdf_inside, BBox, BBOX_ENLARGE, BBOX_MIN_HALF_EXTENT};
pub use util::MIN_SEGMENT;

pub use glam::Vec3;
pub use strandhead_geom::sdf::SdfGrid;
pub use strandhead_geom::StrandSet;

/// The paper's loss weights (supplement).
pub mod weights {
    /// λ_ori
    pub const ORI: f64 = 1e4;
    /// λ_cur
    pub const CUR: f64 = 1e4;
    /// λ_bbox
    pub const BBOX: f64 = 1e3;
    /// λ_face
    pub const FACE: f64 = 1e3;
    /// λ_colli
    pub const COLLI: f64 = 1e3;
}
