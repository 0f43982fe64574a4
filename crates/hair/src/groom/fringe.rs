//! Fringe: hair from the front hairline falls over the forehead and is cut there.
//!
//! Its work is done in the growth (the layout's centreline integrator reads the fringe's
//! shape from the growth parameters: which front roots fall forward, the direction they are
//! combed in for a blunt, curtain or side-swept fringe, and the cut line above the eyes), so
//! [`GroomOp::apply`] has nothing left to change.

use super::{GroomContext, GroomOp, GroomState};
use crate::style::StyleParams;
use crate::HairError;
pub use strandhead_spec::groom::Fringe;

impl GroomOp for Fringe {
    fn prepare(&self, p: &mut StyleParams) {
        p.fringe = true;
        p.fringe_shape = Some(*self);
    }

    fn apply(&self, _state: &mut GroomState, _ctx: &GroomContext) -> Result<(), HairError> {
        Ok(())
    }
}
