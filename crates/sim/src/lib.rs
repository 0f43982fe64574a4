//! strandhead-sim: physics of the guide strands on a moving head. It owns the rod solver
//! ([`Simulator`]), rigid head motion ([`HeadMotion`], [`Pose`]), collision response
//! against the head's signed distance field, gravity pre-compensation of the rest state,
//! and the skinning that makes dense hair follow its guides ([`Skinning`]).
//!
//! It must not know about prompts, hairstyles or file formats: it takes strands
//! (`strandhead_geom::StrandSet`, head rest frame, root first) and a head SDF
//! (`strandhead_geom::sdf::SdfGrid`, negative inside) and returns strands.
//!
//! # Model
//! Each guide is a chain of particles (one per strand point), integrated with
//! position-based dynamics (symplectic Euler prediction, then constraint projection,
//! velocities from the position change), in `substeps` substeps per frame:
//! - **Pinned roots** follow the rigid head pose exactly.
//! - **Bend and twist** (rest-direction matching): every segment is pulled toward its
//!   groomed direction carried rigidly by the head, `x_j − x_{j−1} → R(t)(X_j − X_{j−1})`,
//!   moving both ends (the root never). This is a linear, energy-non-increasing projection,
//!   and it holds the whole groomed geometry, including a curl's radius, pitch, handedness
//!   and phase (twist): curls cannot fall flat. A first version used the discrete Darboux
//!   form (rest vectors in parallel-transported frames of the previous segment); it gained
//!   energy from rounding (µm → mm drift at rest) and exploded under a head shake, so it
//!   was replaced; the transported frames remain in [`rod::transported_frames`] for the
//!   skinning.
//! - **Root shape**: near the root (first `root_range` of the length) points are also pulled
//!   toward the groomed shape carried by the head, fading to zero, like a clamped rod.
//! - **Stretch** (inextensible): Gauss–Seidel distance constraints each iteration, then a
//!   final follow-the-leader pass that makes every segment exactly its rest length.
//! - **Velocities** come from the position change, less `ftl_damping` × the final
//!   follow-the-leader correction of the next point (Müller et al. 2012); without it the
//!   correction injects energy and long curls are thrown about under a head shake.
//! - **Collision**: points are pushed out along the SDF gradient (queried in the head
//!   frame through the inverse pose) to stay `collision_margin` outside the head.
//! - **Damping** (exponential velocity decay) and **air drag** against the wind,
//!   perpendicular to the strand.
//! - **Gravity pre-compensation**: the groom is a shape *under gravity*, so at rest its
//!   elastic pre-load balances gravity. That pre-load is applied as a constant body force
//!   fixed in the head's frame, opposite to gravity as felt at the start pose: the groom is
//!   an exact equilibrium (see [`Settle`]); a nod changes the balance, a shake about the
//!   vertical does not.
//!
//! ```
//! use glam::Vec3;
//! use strandhead_geom::{sdf::SdfGrid, StrandSet, TriMesh};
//! use strandhead_sim::{HeadMotion, SimParams, Simulator};
//! // A 2 cm cube "head" and one straight strand hanging off its side.
//! let c = [[-1., -1., -1.], [1., -1., -1.], [1., 1., -1.], [-1., 1., -1.], [-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]];
//! let cube = TriMesh::new(c.iter().map(|v| Vec3::from_array(*v) * 0.01).collect(),
//!     vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]]);
//! let sdf = SdfGrid::from_mesh(&cube, 24, 0.03);
//! let mut hair = StrandSet::new();
//! hair.push_strand_iter((0..10).map(|j| Vec3::new(0.01 + 0.005 * j as f32, 0.0, 0.0)));
//! let mut sim = Simulator::new(&hair, &sdf, HeadMotion::Still, SimParams::default()).unwrap();
//! for _ in 0..24 { sim.step_frame(); }
//! // Gravity pre-compensation: the horizontal strand stays where it was groomed.
//! let tip = sim.positions()[9];
//! assert!(tip.distance(Vec3::new(0.055, 0.0, 0.0)) < 1e-3, "{tip}");
//! ```

mod error;
mod kernel;
pub mod motion;
pub mod rod;
pub mod skin;

pub use error::SimError;
pub use motion::{HeadMotion, Keyframe, Pose};
pub use rod::{Energy, Settle, SimParams, Simulator};
pub use skin::Skinning;
