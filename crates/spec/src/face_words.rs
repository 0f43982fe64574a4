//! Face hair words → [`FaceSpec`]: eyebrow shape and thickness, and facial hair (beard
//! class, moustache style, sideburns, mutton chops, its colour). Owned by the face work
//! (issue 17); [`crate::head_words::parse`] calls [`parse`] as its rule 5, before the hair
//! rules, so "thick" in "a thick mustache" or "gray" in "a gray beard" never reaches them.
//!
//! # Rules
//! - **Brow phrases**: "<word> eyebrows" / "<word> brows" / "<word> eyebrow" with a
//!   thickness or shape word (thick, bushy, thin, sparse, arched, straight, ...); several
//!   words add up. "unibrow" / "monobrow" join the brows over the nose.
//! - **Facial hair**: the longest matching phrase wins per slot: the beard class (stubble,
//!   short, full, long, goatee), the moustache style (plain, pencil, handlebar, walrus,
//!   chevron; "thick mustache" is a chevron), sideburns, mutton chops. A full beard
//!   includes a moustache unless the prompt says "no mustache"; a goatee comes with one.
//! - **Colour**: a hair colour word directly before the facial hair noun ("a gray beard",
//!   "red stubble") sets its colour; otherwise it follows the scalp hair.

use crate::{Decision, Tokens};
use serde::{Deserialize, Serialize};

/// Eyebrows: multipliers on the default brow (1 = average adult).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BrowSpec {
    /// Hairs per area.
    pub density: f32,
    /// Vertical width of the brow.
    pub width: f32,
    /// Hair length.
    pub length: f32,
    /// Rise of the arch: 0 straight, 0.5 average, 1 high arch.
    pub arch: f32,
    /// Scatter of the hair directions: 0 groomed, 1 bushy.
    pub unruly: f32,
    /// Brows joined over the nose.
    pub unibrow: bool,
}

impl Default for BrowSpec {
    fn default() -> Self {
        BrowSpec { density: 1.0, width: 1.0, length: 1.0, arch: 0.5, unruly: 0.25, unibrow: false }
    }
}

/// The beard's length class (and the goatee, a chin-only beard).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BeardStyle {
    /// 1–3 mm over the whole beard zone.
    Stubble,
    /// 0.5–2 cm.
    Short,
    /// 2–6 cm.
    Full,
    /// More than 8 cm.
    Long,
    /// Chin and the band around the mouth only, 1–4 cm.
    Goatee,
}

/// Moustache styles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MoustacheStyle {
    /// Medium, over the whole upper lip.
    Plain,
    /// A thin trimmed line just above the lip.
    Pencil,
    /// Long, the ends curled up.
    Handlebar,
    /// Long and thick, hanging over the mouth.
    Walrus,
    /// Thick, wide, covering the top of the lip.
    Chevron,
}

/// Face hair the prompt asks for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaceSpec {
    pub brows: BrowSpec,
    pub beard: Option<BeardStyle>,
    pub moustache: Option<MoustacheStyle>,
    pub sideburns: bool,
    pub mutton_chops: bool,
    /// Colour name (a hair colour) of the facial hair, when the prompt gives one.
    pub facial_hair_color: Option<String>,
}

impl FaceSpec {
    /// True when the prompt asks for any facial hair.
    pub fn has_facial_hair(&self) -> bool {
        self.beard.is_some() || self.moustache.is_some() || self.sideburns || self.mutton_chops
    }
}

/// Brow words: (word, density ×, width ×, length ×, arch Δ, unruly Δ).
const BROW_WORDS: &[(&str, f32, f32, f32, f32, f32)] = &[
    ("thick", 1.5, 1.35, 1.1, 0.0, 0.1),
    ("bushy", 1.7, 1.4, 1.5, 0.0, 0.55),
    ("heavy", 1.5, 1.3, 1.2, -0.1, 0.2),
    ("full", 1.35, 1.2, 1.05, 0.0, 0.05),
    ("bold", 1.35, 1.25, 1.05, 0.0, 0.0),
    ("thin", 0.65, 0.55, 0.9, 0.0, -0.15),
    ("sparse", 0.45, 0.9, 0.9, 0.0, 0.0),
    ("plucked", 0.6, 0.45, 0.8, 0.15, -0.2),
    ("arched", 1.0, 1.0, 1.0, 0.4, 0.0),
    ("high arched", 1.0, 0.95, 1.0, 0.5, 0.0),
    ("straight", 1.0, 1.0, 1.0, -0.45, -0.05),
    ("flat", 1.0, 1.0, 1.0, -0.45, 0.0),
    ("groomed", 1.0, 1.0, 0.95, 0.0, -0.2),
    ("wild", 1.2, 1.15, 1.3, 0.0, 0.5),
    ("unruly", 1.2, 1.15, 1.3, 0.0, 0.5),
];

/// Facial hair phrases, longest first within each slot.
enum Slot {
    Beard(BeardStyle),
    Moustache(MoustacheStyle),
    Sideburns,
    MuttonChops,
}

const FACIAL_HAIR: &[(&str, Slot)] = &[
    ("five o'clock shadow", Slot::Beard(BeardStyle::Stubble)),
    ("five o clock shadow", Slot::Beard(BeardStyle::Stubble)),
    ("designer stubble", Slot::Beard(BeardStyle::Stubble)),
    ("stubble", Slot::Beard(BeardStyle::Stubble)),
    ("stubbly", Slot::Beard(BeardStyle::Stubble)),
    ("unshaven", Slot::Beard(BeardStyle::Stubble)),
    ("short beard", Slot::Beard(BeardStyle::Short)),
    ("trimmed beard", Slot::Beard(BeardStyle::Short)),
    ("neat beard", Slot::Beard(BeardStyle::Short)),
    ("full beard", Slot::Beard(BeardStyle::Full)),
    ("thick beard", Slot::Beard(BeardStyle::Full)),
    ("bushy beard", Slot::Beard(BeardStyle::Full)),
    ("long beard", Slot::Beard(BeardStyle::Long)),
    ("flowing beard", Slot::Beard(BeardStyle::Long)),
    ("wizard beard", Slot::Beard(BeardStyle::Long)),
    ("beard", Slot::Beard(BeardStyle::Full)),
    ("bearded", Slot::Beard(BeardStyle::Full)),
    ("goatee", Slot::Beard(BeardStyle::Goatee)),
    ("pencil mustache", Slot::Moustache(MoustacheStyle::Pencil)),
    ("pencil moustache", Slot::Moustache(MoustacheStyle::Pencil)),
    ("thin mustache", Slot::Moustache(MoustacheStyle::Pencil)),
    ("thin moustache", Slot::Moustache(MoustacheStyle::Pencil)),
    ("handlebar mustache", Slot::Moustache(MoustacheStyle::Handlebar)),
    ("handlebar moustache", Slot::Moustache(MoustacheStyle::Handlebar)),
    ("walrus mustache", Slot::Moustache(MoustacheStyle::Walrus)),
    ("walrus moustache", Slot::Moustache(MoustacheStyle::Walrus)),
    ("chevron mustache", Slot::Moustache(MoustacheStyle::Chevron)),
    ("chevron moustache", Slot::Moustache(MoustacheStyle::Chevron)),
    ("thick mustache", Slot::Moustache(MoustacheStyle::Chevron)),
    ("thick moustache", Slot::Moustache(MoustacheStyle::Chevron)),
    ("bushy mustache", Slot::Moustache(MoustacheStyle::Walrus)),
    ("bushy moustache", Slot::Moustache(MoustacheStyle::Walrus)),
    ("mustache", Slot::Moustache(MoustacheStyle::Plain)),
    ("moustache", Slot::Moustache(MoustacheStyle::Plain)),
    ("mustached", Slot::Moustache(MoustacheStyle::Plain)),
    ("moustached", Slot::Moustache(MoustacheStyle::Plain)),
    ("sideburns", Slot::Sideburns),
    ("mutton chops", Slot::MuttonChops),
    ("muttonchops", Slot::MuttonChops),
    ("mutton chop sideburns", Slot::MuttonChops),
];

fn words_of(toks: &Tokens, r: &std::ops::Range<usize>) -> String {
    toks.words[r.clone()].iter().map(|t| t.text.as_str()).collect::<Vec<_>>().join(" ")
}

fn decide(d: &mut Vec<Decision>, words: &str, field: &str, value: String, rule: &str) {
    d.push(Decision { words: words.to_string(), field: field.to_string(), value, rule: rule.to_string() });
}

/// Reads the face hair words from `toks`, marking what it uses. Returns the spec and the
/// words of the facial hair phrases matched (for [`crate::head_words::HeadSpec::facial_hair`]).
pub fn parse(toks: &mut Tokens, decisions: &mut Vec<Decision>) -> (FaceSpec, Option<String>) {
    let mut face = FaceSpec::default();
    parse_brows(toks, decisions, &mut face.brows);
    let mut matched: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    let mut order: Vec<&(&str, Slot)> = FACIAL_HAIR.iter().collect();
    order.sort_by_key(|(p, _)| std::cmp::Reverse(p.split([' ', '-']).count()));
    for (phrase, slot) in order {
        while let Some(mut r) = toks.take(phrase) {
            let mut w = words_of(toks, &r);
            let (field, value) = match slot {
                Slot::Beard(b) => {
                    face.beard = Some(*b);
                    ("face.beard", format!("{b:?}").to_lowercase())
                }
                Slot::Moustache(m) => {
                    face.moustache = Some(*m);
                    ("face.moustache", format!("{m:?}").to_lowercase())
                }
                Slot::Sideburns => {
                    face.sideburns = true;
                    ("face.sideburns", "true".into())
                }
                Slot::MuttonChops => {
                    face.mutton_chops = true;
                    ("face.mutton_chops", "true".into())
                }
            };
            decide(decisions, &w, field, value, "facial hair phrase");
            // A hair colour right before the phrase colours the facial hair.
            if r.start > 0 && !toks.words[r.start - 1].used {
                let prev = toks.words[r.start - 1].text.clone();
                if let Some(c) = crate::hair_words::color_by_name(&prev) {
                    toks.words[r.start - 1].used = true;
                    face.facial_hair_color = Some(c.name.clone());
                    w = format!("{prev} {w}");
                    r.start -= 1;
                    decide(decisions, &w, "face.facial_hair_color", c.name, "colour word before facial hair");
                }
            }
            matched.push((r, w));
        }
    }
    if face.beard.is_some_and(|b| matches!(b, BeardStyle::Full | BeardStyle::Long | BeardStyle::Goatee))
        && face.moustache.is_none()
    {
        face.moustache = Some(MoustacheStyle::Plain);
        decide(
            decisions,
            "(beard)",
            "face.moustache",
            "plain".into(),
            "a full, long or goatee beard comes with a moustache",
        );
    }
    matched.sort_by_key(|m| m.0.start);
    let words = (!matched.is_empty()).then(|| matched.iter().map(|m| m.1.as_str()).collect::<Vec<_>>().join(", "));
    (face, words)
}

/// Brow words before each brow noun, walking back from the noun ("thick arched
/// eyebrows"). Words an earlier rule took count too: the feature phrase "arched eyebrows"
/// sets MakeHuman's brow target and the strands' arch alike.
fn parse_brows(toks: &mut Tokens, decisions: &mut Vec<Decision>, brows: &mut BrowSpec) {
    for w in ["unibrow", "monobrow", "uni brow"] {
        while let Some(r) = toks.take(w) {
            brows.unibrow = true;
            decide(decisions, &words_of(toks, &r), "face.brows.unibrow", "true".into(), "brow word");
        }
    }
    let is_noun = |t: &str| matches!(t, "eyebrows" | "eyebrow" | "brows");
    for i in 0..toks.words.len() {
        if !is_noun(&toks.words[i].text) {
            continue;
        }
        let mut j = i;
        let mut any = false;
        while j > 0 {
            // Two-word brow words first ("high arched").
            let two = (j >= 2).then(|| format!("{} {}", toks.words[j - 2].text, toks.words[j - 1].text));
            let hit = two
                .as_deref()
                .and_then(|t| BROW_WORDS.iter().find(|w| w.0 == t).map(|w| (w, 2)))
                .or_else(|| BROW_WORDS.iter().find(|w| w.0 == toks.words[j - 1].text).map(|w| (w, 1)));
            let Some((&(word, dens, width, len, arch, unruly), n)) = hit else { break };
            j -= n;
            brows.density *= dens;
            brows.width *= width;
            brows.length *= len;
            brows.arch = (brows.arch + arch).clamp(0.0, 1.0);
            brows.unruly = (brows.unruly + unruly).clamp(0.0, 1.0);
            let value = format!(
                "density ×{:.2}, width ×{:.2}, length ×{:.2}, arch {:.2}, unruly {:.2}",
                brows.density, brows.width, brows.length, brows.arch, brows.unruly
            );
            decide(decisions, &format!("{word} {}", toks.words[i].text), "face.brows", value, "brow word");
            any = true;
        }
        if any {
            for t in &mut toks.words[j..=i] {
                t.used = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::parse_prompt;

    use super::*;

    fn face(p: &str) -> FaceSpec {
        parse_prompt(p).unwrap().head.face
    }

    #[test]
    fn beard_classes_and_moustaches() {
        assert_eq!(face("a man with stubble").beard, Some(BeardStyle::Stubble));
        assert_eq!(face("a man with stubble").moustache, None);
        assert_eq!(face("a man with a short beard").beard, Some(BeardStyle::Short));
        assert_eq!(face("a bearded man").beard, Some(BeardStyle::Full));
        assert_eq!(face("a wizard with a long beard").beard, Some(BeardStyle::Long));
        let g = face("a man with a goatee");
        assert_eq!((g.beard, g.moustache), (Some(BeardStyle::Goatee), Some(MoustacheStyle::Plain)));
        assert_eq!(face("a man with a thick mustache").moustache, Some(MoustacheStyle::Chevron));
        assert_eq!(face("a man with a handlebar moustache").moustache, Some(MoustacheStyle::Handlebar));
        assert_eq!(face("a man with a pencil mustache").beard, None);
        let m = face("a man with mutton chops and sideburns");
        assert!(m.mutton_chops && m.sideburns && m.beard.is_none());
        assert!(!face("a woman with long hair").has_facial_hair());
    }

    #[test]
    fn facial_hair_words_do_not_reach_the_hair_rules() {
        let s = parse_prompt("A strong American man with a gray beard and a curly silver haircut.").unwrap();
        assert_eq!(s.head.face.facial_hair_color.as_deref(), Some("gray"));
        assert_eq!(s.head.face.beard, Some(BeardStyle::Full));
        assert_eq!(s.hair.color.name, "silver");
        let s = parse_prompt("a man with a thick mustache and short brown hair").unwrap();
        assert_eq!(s.head.face.moustache, Some(MoustacheStyle::Chevron));
        assert_eq!(s.head.face.facial_hair_color, None);
        assert_eq!(s.hair.color.name, "brown");
        assert!(!s.ignored.contains(&"thick".to_string()));
    }

    #[test]
    fn brow_words_change_the_brows_only() {
        let d = face("a woman");
        assert_eq!(d.brows, BrowSpec::default());
        let b = face("a man with bushy eyebrows");
        assert!(b.brows.density > 1.5 && b.brows.width > 1.3 && b.brows.unruly > 0.5);
        assert!(!b.has_facial_hair());
        let t = face("a woman with thin arched brows");
        assert!(t.brows.width < 0.7 && t.brows.arch > 0.8, "{:?}", t.brows);
        let s = parse_prompt("a woman with thin arched brows").unwrap();
        assert!(s.ignored.is_empty(), "{:?}", s.ignored);
        assert!(face("a man with a unibrow").brows.unibrow);
        assert!(face("straight eyebrows").brows.arch < 0.1);
        // "thin" next to "brows" is not the person's build.
        assert_eq!(parse_prompt("a woman with thin eyebrows").unwrap().head.weight, 0.5);
    }
}
