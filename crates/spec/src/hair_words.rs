//! Hair words → [`HairSpec`] (style, length, curliness, colour, volume, parting, fringe).
//! Owned by the hairstyle work (issue 4).

use crate::{head_words::HeadSpec, Decision, Tokens};
use serde::{Deserialize, Serialize};

/// The hair a prompt asks for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HairSpec {}

/// Reads hair words from `toks`, marking what it uses. `head` gives context (e.g. gender
/// for the default style).
pub fn parse(_toks: &mut Tokens, _head: &HeadSpec, _decisions: &mut Vec<Decision>) -> HairSpec {
    HairSpec::default()
}
