//! Head words → [`HeadSpec`] (gender, age, build, ethnicity, features, skin tone).
//! Owned by the parametric-head work (issue 3).

use crate::{Decision, Tokens};
use serde::{Deserialize, Serialize};

/// Head attributes read from the prompt.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeadSpec {}

/// Reads head words from `toks`, marking what it uses.
pub fn parse(_toks: &mut Tokens, _decisions: &mut Vec<Decision>) -> HeadSpec {
    HeadSpec::default()
}
