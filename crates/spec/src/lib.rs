//! Prompt → [`Spec`]: the one parser that turns a text prompt into typed head attributes
//! ([`head_words`]) and a hair spec ([`hair_words`]), recording every decision (which words
//! led to which value, by which rule) and every word it did not use.
//!
//! This crate knows words and numbers only: it must not know about meshes, assets, strands
//! or rendering. The head and hair crates read the spec it produces.
//!
//! ```
//! let spec = strandhead_spec::parse_prompt("A man with short curly black hair").unwrap();
//! assert!(!spec.ignored.contains(&"with".to_string())); // stop words are never "ignored"
//! use strandhead_spec::hair_words::{Curliness, LengthClass, Style};
//! assert_eq!(spec.hair.style, Style::Curly);
//! assert_eq!(spec.hair.length, LengthClass::Short);
//! assert_eq!(spec.hair.curliness, Curliness::Curly);
//! assert_eq!(spec.hair.c_target, 0.2);
//! assert_eq!(spec.hair.color.name, "black");
//! let why = spec.decisions.iter().find(|d| d.field == "hair.color").unwrap();
//! assert_eq!(why.words, "black");
//! ```

pub mod braid_words;
pub mod edit_words;
pub mod groom;
mod groom_presets;
pub mod hair_words;
pub mod head_words;
pub mod style_words;
pub mod tokens;

use serde::{Deserialize, Serialize};
pub use tokens::{Token, Tokens};

/// Longest prompt we accept, in bytes; longer input is refused with a clear message rather
/// than silently truncated.
pub const MAX_PROMPT_BYTES: usize = 2048;

/// One choice the parser made, for the user to read in `spec.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The prompt words that triggered it (or `"(default)"`).
    pub words: String,
    /// The spec field that was set, e.g. `hair.curliness` or `head.targets.ears/big`.
    pub field: String,
    /// The value, as text.
    pub value: String,
    /// Why: the rule, in a few words.
    pub rule: String,
}

/// Everything one prompt asks for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    pub prompt: String,
    pub head: head_words::HeadSpec,
    pub hair: hair_words::HairSpec,
    pub decisions: Vec<Decision>,
    /// Words that no rule used (stop words excluded).
    pub ignored: Vec<String>,
}

/// Why a prompt could not be parsed.
#[derive(Debug, PartialEq)]
pub enum SpecError {
    TooLong { bytes: usize },
}

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpecError::TooLong { bytes } => write!(
                f,
                "prompt is {bytes} bytes; the limit is {MAX_PROMPT_BYTES} (describe the person and the hair in a sentence or two)"
            ),
        }
    }
}

impl std::error::Error for SpecError {}

/// Parses a prompt. An empty prompt or one without hair or head words is not an error: it
/// gives the defaults, and the decisions say so.
pub fn parse_prompt(prompt: &str) -> Result<Spec, SpecError> {
    if prompt.len() > MAX_PROMPT_BYTES {
        return Err(SpecError::TooLong { bytes: prompt.len() });
    }
    let mut toks = Tokens::new(prompt);
    let mut decisions = Vec::new();
    // Head words first: they claim person words ("grandmother", "beard") that the hair
    // parser would otherwise see as context only.
    let head = head_words::parse(&mut toks, &mut decisions);
    let hair = hair_words::parse(&mut toks, &head, &mut decisions);
    let ignored = toks.unused_words();
    Ok(Spec { prompt: prompt.to_string(), head, hair, decisions, ignored })
}
