//! Head words → [`HeadSpec`] (gender, age, build, ethnicity, facial features, skin tone).
//! Owned by the parametric-head work (issue 3).
//!
//! The spec speaks MakeHuman's language so the head crate can apply it without further
//! interpretation: macro values in 0..1 (gender, weight, muscle, proportions, height), age
//! in years, ethnicity weights that sum to 1, and detail modifiers keyed
//! `"<group>/<modifier>"` as in MakeHuman's `targets/target.json` (for example
//! `"ears/ear-scale-decr-incr"`), with a signed value in -1..1: negative selects the first
//! named target (`decr`), positive the second (`incr`); one-sided modifiers (for example
//! `"head/head-oval"`) take 0..1. Sided modifiers act on both sides.
//!
//! # Rules, in the order they run
//!
//! 1. **Known people**: a handful of public figures' names (the paper's prompts name some)
//!    set gender, an approximate age and ancestry mix; the decision says it is an
//!    approximation of public appearance, nothing more.
//! 2. **Colour words before a person noun are ethnicity**: "black woman", "white man" set
//!    ethnicity and consume only the colour word (the noun stays for rule 6; the hair rules
//!    never see this "black").
//! 3. **Ethnicity and nationality words** ("African", "Asian", "Hispanic", "European", ...)
//!    set the three ethnicity weights; the last one wins. Nationalities with no single
//!    ancestry ("American") keep the even mix, and the decision says so.
//! 4. **Facial feature phrases** ("big ears", "strong jawline", "full lips", "deep-set
//!    eyes", ...) add MakeHuman detail modifiers; several phrases on one modifier add up,
//!    clamped to -1..1. Feature phrases are matched before single words, so "thin lips"
//!    never makes the person thin and "straight nose" never reaches the hair rules.
//! 5. **Facial hair** ("beard", "gray beard", "stubble", ...) is recorded, not modelled.
//! 6. **Person nouns** set gender and a default age ("grandmother": female, 72; "boy":
//!    male, 12; "man": male, adult); **age words** ("baby", "teen", "middle-aged",
//!    "elderly", "30-year-old", ...) set the age and beat a noun's default.
//! 7. **Build words** set the weight ("fat", "thin", ...) and muscle ("muscular",
//!    "strong", ...) macros; **skin tone words** ("pale", "tanned", "dark-skinned") shift
//!    the tone; "wrinkles" adds the head-age target.
//! 8. **Defaults**: gender 0.5 (androgynous) when no gender word, age 25 when no age,
//!    macros at 0.5, ethnicities even. Each default used is a decision too.

use crate::{Decision, Tokens};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Head attributes read from the prompt (or given as JSON with `--spec`; missing fields
/// take their defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadSpec {
    /// 0 = female, 1 = male (MakeHuman's gender macro).
    pub gender: f32,
    /// Age in years, 1..=90 (MakeHuman's age range).
    pub age_years: f32,
    /// MakeHuman weight macro, 0 (min) .. 0.5 (average) .. 1 (max).
    pub weight: f32,
    /// MakeHuman muscle macro, 0 .. 0.5 (average) .. 1.
    pub muscle: f32,
    /// MakeHuman body proportions, 0 (uncommon) .. 0.5 (regular) .. 1 (ideal).
    pub proportions: f32,
    /// MakeHuman height macro, 0 .. 0.5 .. 1 (mostly moves the body below the head).
    pub height: f32,
    /// Ethnicity weights; normalised to sum to 1 before use.
    pub african: f32,
    pub asian: f32,
    pub caucasian: f32,
    /// Detail modifiers, `"<group>/<modifier>"` → signed value (see the module notes).
    pub targets: BTreeMap<String, f32>,
    /// Skin colour (sRGB, 0..1); `None` derives it from the ethnicity weights and tone.
    pub skin_srgb: Option<[f32; 3]>,
    /// Skin lightness shift from tone words, -1 (darker) .. 1 (lighter).
    pub skin_tone: f32,
    /// Facial hair the prompt mentions ("beard", "gray beard", "stubble", ...). The head
    /// carries no facial hair geometry; the hair stage may grow it.
    pub facial_hair: Option<String>,
}

impl Default for HeadSpec {
    fn default() -> Self {
        HeadSpec {
            gender: 0.5,
            age_years: 25.0,
            weight: 0.5,
            muscle: 0.5,
            proportions: 0.5,
            height: 0.5,
            african: 1.0 / 3.0,
            asian: 1.0 / 3.0,
            caucasian: 1.0 / 3.0,
            targets: BTreeMap::new(),
            skin_srgb: None,
            skin_tone: 0.0,
            facial_hair: None,
        }
    }
}

impl HeadSpec {
    /// True when the spec describes a man or boy (gender above one half).
    pub fn is_male(&self) -> bool {
        self.gender > 0.5
    }

    /// MakeHuman's age macro (0..1) for [`age_years`](Self::age_years): 1 year → 0,
    /// 25 → 0.5, 90 → 1, piecewise linear.
    pub fn age_macro(&self) -> f32 {
        age_years_to_macro(self.age_years)
    }
}

/// MakeHuman's mapping from years to the age macro value: 1..25 years on 0..0.5, 25..90
/// on 0.5..1. Its age targets sit at baby = 0 (1 year), child = 0.1875 (10 years),
/// young = 0.5 (25 years) and old = 1 (90 years).
pub fn age_years_to_macro(years: f32) -> f32 {
    let y = years.clamp(1.0, 90.0);
    if y < 25.0 {
        (y - 1.0) / 48.0
    } else {
        0.5 + (y - 25.0) / 130.0
    }
}

/// Person nouns: (phrase, gender, default age in years).
const PERSON_NOUNS: &[(&str, Option<f32>, Option<f32>)] = &[
    ("grandmother", Some(0.0), Some(72.0)),
    ("grandma", Some(0.0), Some(72.0)),
    ("granny", Some(0.0), Some(75.0)),
    ("grandfather", Some(1.0), Some(72.0)),
    ("grandpa", Some(1.0), Some(72.0)),
    ("old lady", Some(0.0), Some(72.0)),
    ("old man", Some(1.0), Some(72.0)),
    ("woman", Some(0.0), None),
    ("women", Some(0.0), None),
    ("lady", Some(0.0), None),
    ("female", Some(0.0), None),
    ("wife", Some(0.0), None),
    ("mother", Some(0.0), Some(38.0)),
    ("mom", Some(0.0), Some(38.0)),
    ("queen", Some(0.0), None),
    ("princess", Some(0.0), Some(20.0)),
    ("actress", Some(0.0), None),
    ("businesswoman", Some(0.0), None),
    ("girl", Some(0.0), Some(12.0)),
    ("schoolgirl", Some(0.0), Some(12.0)),
    ("daughter", Some(0.0), Some(12.0)),
    ("she", Some(0.0), None),
    ("man", Some(1.0), None),
    ("men", Some(1.0), None),
    ("male", Some(1.0), None),
    ("guy", Some(1.0), None),
    ("gentleman", Some(1.0), None),
    ("husband", Some(1.0), None),
    ("father", Some(1.0), Some(40.0)),
    ("dad", Some(1.0), Some(40.0)),
    ("king", Some(1.0), None),
    ("prince", Some(1.0), Some(20.0)),
    ("actor", Some(1.0), None),
    ("businessman", Some(1.0), None),
    ("boy", Some(1.0), Some(12.0)),
    ("schoolboy", Some(1.0), Some(12.0)),
    ("son", Some(1.0), Some(12.0)),
    ("he", Some(1.0), None),
    ("person", None, None),
    ("people", None, None),
    ("child", None, Some(8.0)),
    ("kid", None, Some(8.0)),
    ("baby", None, Some(1.0)),
    ("infant", None, Some(1.0)),
    ("toddler", None, Some(2.0)),
];

/// Age words: (phrase, years). Matched longest first.
const AGE_WORDS: &[(&str, f32)] = &[
    ("very old", 85.0),
    ("middle aged", 45.0),
    ("middle age", 45.0),
    ("elderly", 72.0),
    ("old", 68.0),
    ("aged", 70.0),
    ("senior", 70.0),
    ("mature", 52.0),
    ("adult", 30.0),
    ("young", 22.0),
    ("youthful", 20.0),
    ("teenage", 15.0),
    ("teenager", 15.0),
    ("teen", 15.0),
    ("adolescent", 15.0),
];

/// Ethnicity words: (phrase, african, asian, caucasian).
const ETHNICITY: &[(&str, [f32; 3])] = &[
    ("african american", [0.8, 0.0, 0.2]),
    ("african", [1.0, 0.0, 0.0]),
    ("nigerian", [1.0, 0.0, 0.0]),
    ("kenyan", [1.0, 0.0, 0.0]),
    ("ethiopian", [0.9, 0.0, 0.1]),
    ("ghanaian", [1.0, 0.0, 0.0]),
    ("jamaican", [0.85, 0.0, 0.15]),
    ("east asian", [0.0, 1.0, 0.0]),
    ("asian", [0.0, 1.0, 0.0]),
    ("chinese", [0.0, 1.0, 0.0]),
    ("japanese", [0.0, 1.0, 0.0]),
    ("korean", [0.0, 1.0, 0.0]),
    ("vietnamese", [0.0, 1.0, 0.0]),
    ("thai", [0.0, 1.0, 0.0]),
    ("filipino", [0.0, 0.9, 0.1]),
    ("south asian", [0.1, 0.3, 0.6]),
    ("indian", [0.1, 0.3, 0.6]),
    ("pakistani", [0.1, 0.25, 0.65]),
    ("european", [0.0, 0.0, 1.0]),
    ("caucasian", [0.0, 0.0, 1.0]),
    ("scandinavian", [0.0, 0.0, 1.0]),
    ("nordic", [0.0, 0.0, 1.0]),
    ("british", [0.0, 0.0, 1.0]),
    ("english", [0.0, 0.0, 1.0]),
    ("irish", [0.0, 0.0, 1.0]),
    ("scottish", [0.0, 0.0, 1.0]),
    ("german", [0.0, 0.0, 1.0]),
    ("french", [0.0, 0.0, 1.0]),
    ("italian", [0.0, 0.0, 1.0]),
    ("spanish", [0.0, 0.0, 1.0]),
    ("greek", [0.0, 0.0, 1.0]),
    ("russian", [0.0, 0.05, 0.95]),
    ("polish", [0.0, 0.0, 1.0]),
    ("hispanic", [0.15, 0.25, 0.6]),
    ("latino", [0.15, 0.25, 0.6]),
    ("latina", [0.15, 0.25, 0.6]),
    ("latinx", [0.15, 0.25, 0.6]),
    ("mexican", [0.05, 0.35, 0.6]),
    ("brazilian", [0.25, 0.1, 0.65]),
    ("middle eastern", [0.1, 0.05, 0.85]),
    ("arab", [0.1, 0.05, 0.85]),
    ("arabic", [0.1, 0.05, 0.85]),
    ("persian", [0.05, 0.05, 0.9]),
    ("turkish", [0.05, 0.1, 0.85]),
];

/// Nationalities with no single ancestry: consumed, the even mix kept.
const MIXED_NATIONALITIES: &[&str] = &["american", "canadian", "australian", "brazilian-american", "british-asian"];

/// Colour words that mean ethnicity directly before a person noun.
const COLOUR_ETHNICITY: &[(&str, [f32; 3], f32)] =
    &[("black", [1.0, 0.0, 0.0], 0.0), ("white", [0.0, 0.0, 1.0], 0.0), ("brown", [0.3, 0.2, 0.5], -0.4)];

/// Nouns a colour word may qualify as ethnicity (rule 2).
const PERSON_FOR_COLOUR: &[&str] = &[
    "man",
    "woman",
    "men",
    "women",
    "girl",
    "boy",
    "person",
    "people",
    "lady",
    "guy",
    "child",
    "kid",
    "teen",
    "teenager",
    "grandmother",
    "grandfather",
    "grandma",
    "grandpa",
    "gentleman",
    "male",
    "female",
    "baby",
];

/// A detail-modifier change.
type Mods = &'static [(&'static str, f32)];

/// Facial feature phrases → detail modifiers (rule 4). Longest phrases first within the
/// table is not needed: matching runs over the phrases sorted by word count.
const FEATURES: &[(&str, Mods)] = &[
    // Ears.
    ("big ears", &[("ears/ear-scale-decr-incr", 0.9)]),
    ("large ears", &[("ears/ear-scale-decr-incr", 0.9)]),
    ("huge ears", &[("ears/ear-scale-decr-incr", 1.0)]),
    ("small ears", &[("ears/ear-scale-decr-incr", -0.9)]),
    ("tiny ears", &[("ears/ear-scale-decr-incr", -1.0)]),
    ("protruding ears", &[("ears/ear-wing-decr-incr", 0.9), ("ears/ear-scale-decr-incr", 0.3)]),
    ("prominent ears", &[("ears/ear-wing-decr-incr", 0.8), ("ears/ear-scale-decr-incr", 0.4)]),
    ("sticking out ears", &[("ears/ear-wing-decr-incr", 0.9)]),
    ("jug ears", &[("ears/ear-wing-decr-incr", 1.0), ("ears/ear-scale-decr-incr", 0.4)]),
    ("pointed ears", &[("ears/ear-shape-pointed-triangle", -1.0)]),
    ("pointy ears", &[("ears/ear-shape-pointed-triangle", -1.0)]),
    ("elf ears", &[("ears/ear-shape-pointed-triangle", -1.0), ("ears/ear-scale-vert-decr-incr", 0.6)]),
    ("elven ears", &[("ears/ear-shape-pointed-triangle", -1.0), ("ears/ear-scale-vert-decr-incr", 0.6)]),
    ("long earlobes", &[("ears/ear-lobe-decr-incr", 0.9)]),
    // Nose.
    (
        "big nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", 0.5),
            ("nose/nose-scale-vert-decr-incr", 0.5),
            ("nose/nose-scale-depth-decr-incr", 0.5),
        ],
    ),
    (
        "large nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", 0.5),
            ("nose/nose-scale-vert-decr-incr", 0.5),
            ("nose/nose-scale-depth-decr-incr", 0.5),
        ],
    ),
    (
        "small nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", -0.5),
            ("nose/nose-scale-vert-decr-incr", -0.5),
            ("nose/nose-scale-depth-decr-incr", -0.5),
        ],
    ),
    (
        "little nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", -0.5),
            ("nose/nose-scale-vert-decr-incr", -0.5),
            ("nose/nose-scale-depth-decr-incr", -0.5),
        ],
    ),
    (
        "button nose",
        &[
            ("nose/nose-scale-vert-decr-incr", -0.5),
            ("nose/nose-point-down-up", 0.6),
            ("nose/nose-volume-decr-incr", -0.3),
        ],
    ),
    (
        "sharp nose",
        &[
            ("nose/nose-point-width-decr-incr", -0.8),
            ("nose/nose-scale-horiz-decr-incr", -0.4),
            ("nose/nose-nostrils-width-decr-incr", -0.4),
            ("nose/nose-scale-depth-decr-incr", 0.3),
        ],
    ),
    ("pointed nose", &[("nose/nose-point-width-decr-incr", -0.8), ("nose/nose-scale-depth-decr-incr", 0.4)]),
    ("pointy nose", &[("nose/nose-point-width-decr-incr", -0.8), ("nose/nose-scale-depth-decr-incr", 0.4)]),
    ("narrow nose", &[("nose/nose-scale-horiz-decr-incr", -0.7), ("nose/nose-nostrils-width-decr-incr", -0.5)]),
    ("thin nose", &[("nose/nose-scale-horiz-decr-incr", -0.7), ("nose/nose-nostrils-width-decr-incr", -0.5)]),
    (
        "broad nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", 0.8),
            ("nose/nose-flaring-decr-incr", 0.6),
            ("nose/nose-nostrils-width-decr-incr", 0.6),
        ],
    ),
    (
        "wide nose",
        &[
            ("nose/nose-scale-horiz-decr-incr", 0.8),
            ("nose/nose-flaring-decr-incr", 0.6),
            ("nose/nose-nostrils-width-decr-incr", 0.6),
        ],
    ),
    (
        "flat nose",
        &[
            ("nose/nose-scale-depth-decr-incr", -0.6),
            ("nose/nose-scale-horiz-decr-incr", 0.5),
            ("nose/nose-flaring-decr-incr", 0.4),
        ],
    ),
    (
        "straight nose",
        &[
            ("nose/nose-hump-decr-incr", -0.7),
            ("nose/nose-curve-concave-convex", 0.0),
            ("nose/nose-greek-decr-incr", 0.3),
        ],
    ),
    (
        "hooked nose",
        &[
            ("nose/nose-hump-decr-incr", 0.8),
            ("nose/nose-point-down-up", -0.5),
            ("nose/nose-curve-concave-convex", 0.6),
        ],
    ),
    ("aquiline nose", &[("nose/nose-hump-decr-incr", 0.7), ("nose/nose-curve-concave-convex", 0.6)]),
    ("roman nose", &[("nose/nose-hump-decr-incr", 0.7), ("nose/nose-curve-concave-convex", 0.5)]),
    ("upturned nose", &[("nose/nose-point-down-up", 0.8)]),
    ("snub nose", &[("nose/nose-point-down-up", 0.7), ("nose/nose-scale-vert-decr-incr", -0.4)]),
    ("long nose", &[("nose/nose-scale-vert-decr-incr", 0.7)]),
    // Jaw and chin.
    (
        "strong jawline",
        &[
            ("chin/chin-bones-decr-incr", 0.8),
            ("chin/chin-width-decr-incr", 0.5),
            ("chin/chin-prominent-decr-incr", 0.4),
            ("head/head-square", 0.4),
        ],
    ),
    (
        "strong jaw",
        &[
            ("chin/chin-bones-decr-incr", 0.8),
            ("chin/chin-width-decr-incr", 0.5),
            ("chin/chin-prominent-decr-incr", 0.4),
            ("head/head-square", 0.4),
        ],
    ),
    (
        "square jaw",
        &[("chin/chin-bones-decr-incr", 0.7), ("chin/chin-width-decr-incr", 0.6), ("head/head-square", 0.6)],
    ),
    (
        "square jawline",
        &[("chin/chin-bones-decr-incr", 0.7), ("chin/chin-width-decr-incr", 0.6), ("head/head-square", 0.6)],
    ),
    (
        "chiseled jaw",
        &[
            ("chin/chin-bones-decr-incr", 0.7),
            ("chin/chin-prominent-decr-incr", 0.4),
            ("head/head-fat-decr-incr", -0.3),
        ],
    ),
    (
        "chiseled jawline",
        &[
            ("chin/chin-bones-decr-incr", 0.7),
            ("chin/chin-prominent-decr-incr", 0.4),
            ("head/head-fat-decr-incr", -0.3),
        ],
    ),
    (
        "sharp jawline",
        &[
            ("chin/chin-bones-decr-incr", 0.5),
            ("chin/chin-prominent-decr-incr", 0.3),
            ("head/head-fat-decr-incr", -0.4),
            ("cheek/cheek-volume-decr-incr", -0.3),
        ],
    ),
    (
        "sharp jaw",
        &[
            ("chin/chin-bones-decr-incr", 0.5),
            ("chin/chin-prominent-decr-incr", 0.3),
            ("head/head-fat-decr-incr", -0.4),
        ],
    ),
    ("defined jawline", &[("chin/chin-bones-decr-incr", 0.5), ("head/head-fat-decr-incr", -0.3)]),
    ("angular jaw", &[("chin/chin-bones-decr-incr", 0.6), ("head/head-square", 0.3)]),
    ("pointed chin", &[("chin/chin-width-decr-incr", -0.7), ("chin/chin-triangle", 0.6)]),
    ("narrow chin", &[("chin/chin-width-decr-incr", -0.7)]),
    ("double chin", &[("neck/neck-double-decr-incr", 0.9)]),
    ("cleft chin", &[("chin/chin-cleft-decr-incr", 0.9)]),
    ("dimpled chin", &[("chin/chin-cleft-decr-incr", 0.7)]),
    ("weak chin", &[("chin/chin-prominent-decr-incr", -0.8)]),
    ("receding chin", &[("chin/chin-prominent-decr-incr", -0.9)]),
    ("prominent chin", &[("chin/chin-prominent-decr-incr", 0.8), ("chin/chin-height-decr-incr", 0.3)]),
    ("strong chin", &[("chin/chin-prominent-decr-incr", 0.8), ("chin/chin-width-decr-incr", 0.3)]),
    ("big chin", &[("chin/chin-prominent-decr-incr", 0.6), ("chin/chin-height-decr-incr", 0.5)]),
    // Forehead.
    ("wide forehead", &[("forehead/forehead-temple-decr-incr", 0.9), ("forehead/forehead-scale-vert-decr-incr", 0.3)]),
    ("broad forehead", &[("forehead/forehead-temple-decr-incr", 0.9), ("forehead/forehead-scale-vert-decr-incr", 0.3)]),
    ("high forehead", &[("forehead/forehead-scale-vert-decr-incr", 0.9)]),
    ("big forehead", &[("forehead/forehead-scale-vert-decr-incr", 0.8), ("forehead/forehead-temple-decr-incr", 0.4)]),
    ("large forehead", &[("forehead/forehead-scale-vert-decr-incr", 0.8), ("forehead/forehead-temple-decr-incr", 0.4)]),
    ("narrow forehead", &[("forehead/forehead-temple-decr-incr", -0.8)]),
    ("low forehead", &[("forehead/forehead-scale-vert-decr-incr", -0.8)]),
    (
        "small forehead",
        &[("forehead/forehead-scale-vert-decr-incr", -0.7), ("forehead/forehead-temple-decr-incr", -0.3)],
    ),
    ("sloping forehead", &[("forehead/forehead-trans-backward-forward", -0.7)]),
    // Lips and mouth.
    ("full lips", &[("mouth/mouth-upperlip-volume-decr-incr", 0.8), ("mouth/mouth-lowerlip-volume-decr-incr", 0.8)]),
    ("thick lips", &[("mouth/mouth-upperlip-volume-decr-incr", 0.8), ("mouth/mouth-lowerlip-volume-decr-incr", 0.8)]),
    ("plump lips", &[("mouth/mouth-upperlip-volume-decr-incr", 0.8), ("mouth/mouth-lowerlip-volume-decr-incr", 0.9)]),
    (
        "big lips",
        &[
            ("mouth/mouth-upperlip-volume-decr-incr", 0.8),
            ("mouth/mouth-lowerlip-volume-decr-incr", 0.8),
            ("mouth/mouth-scale-horiz-decr-incr", 0.3),
        ],
    ),
    ("pouty lips", &[("mouth/mouth-upperlip-volume-decr-incr", 0.6), ("mouth/mouth-lowerlip-volume-decr-incr", 0.8)]),
    ("thin lips", &[("mouth/mouth-upperlip-volume-decr-incr", -0.8), ("mouth/mouth-lowerlip-volume-decr-incr", -0.8)]),
    ("wide mouth", &[("mouth/mouth-scale-horiz-decr-incr", 0.7)]),
    ("big mouth", &[("mouth/mouth-scale-horiz-decr-incr", 0.6), ("mouth/mouth-scale-vert-decr-incr", 0.3)]),
    ("small mouth", &[("mouth/mouth-scale-horiz-decr-incr", -0.7)]),
    ("narrow mouth", &[("mouth/mouth-scale-horiz-decr-incr", -0.7)]),
    // Eyes and brows.
    (
        "deep set eyes",
        &[
            ("eyes/eye-push1-in-out", -0.8),
            ("eyes/eye-push2-in-out", -0.6),
            ("eyebrows/eyebrows-trans-backward-forward", 0.4),
        ],
    ),
    (
        "deepset eyes",
        &[
            ("eyes/eye-push1-in-out", -0.8),
            ("eyes/eye-push2-in-out", -0.6),
            ("eyebrows/eyebrows-trans-backward-forward", 0.4),
        ],
    ),
    ("sunken eyes", &[("eyes/eye-push1-in-out", -0.9), ("eyes/eye-bag-decr-incr", 0.5)]),
    ("big eyes", &[("eyes/eye-scale-decr-incr", 0.7)]),
    ("large eyes", &[("eyes/eye-scale-decr-incr", 0.7)]),
    ("wide eyes", &[("eyes/eye-scale-decr-incr", 0.5), ("eyes/eye-height2-decr-incr", 0.4)]),
    ("small eyes", &[("eyes/eye-scale-decr-incr", -0.7)]),
    ("narrow eyes", &[("eyes/eye-height2-decr-incr", -0.6)]),
    ("almond eyes", &[("eyes/eye-height2-decr-incr", -0.4), ("eyes/eye-corner2-down-up", 0.4)]),
    ("almond shaped eyes", &[("eyes/eye-height2-decr-incr", -0.4), ("eyes/eye-corner2-down-up", 0.4)]),
    ("hooded eyes", &[("eyes/eye-eyefold-down-up", -0.7)]),
    ("droopy eyes", &[("eyes/eye-corner2-down-up", -0.7)]),
    ("heavy brow", &[("eyebrows/eyebrows-trans-backward-forward", 0.8)]),
    ("prominent brow", &[("eyebrows/eyebrows-trans-backward-forward", 0.8)]),
    ("strong brow", &[("eyebrows/eyebrows-trans-backward-forward", 0.7)]),
    ("arched eyebrows", &[("eyebrows/eyebrows-angle-down-up", 0.7)]),
    ("arched brows", &[("eyebrows/eyebrows-angle-down-up", 0.7)]),
    // Cheeks.
    ("high cheekbones", &[("cheek/cheek-bones-decr-incr", 0.8), ("cheek/cheek-trans-down-up", 0.4)]),
    ("prominent cheekbones", &[("cheek/cheek-bones-decr-incr", 0.9)]),
    ("sharp cheekbones", &[("cheek/cheek-bones-decr-incr", 0.8), ("cheek/cheek-volume-decr-incr", -0.3)]),
    ("chubby cheeks", &[("cheek/cheek-volume-decr-incr", 0.8), ("head/head-fat-decr-incr", 0.3)]),
    ("full cheeks", &[("cheek/cheek-volume-decr-incr", 0.7)]),
    ("round cheeks", &[("cheek/cheek-volume-decr-incr", 0.7)]),
    ("hollow cheeks", &[("cheek/cheek-volume-decr-incr", -0.8), ("cheek/cheek-inner-decr-incr", -0.5)]),
    ("sunken cheeks", &[("cheek/cheek-volume-decr-incr", -0.8), ("cheek/cheek-inner-decr-incr", -0.5)]),
    ("gaunt", &[("cheek/cheek-volume-decr-incr", -0.7), ("head/head-fat-decr-incr", -0.5)]),
    // Face shape.
    ("round face", &[("head/head-round", 0.8), ("head/head-fat-decr-incr", 0.3)]),
    ("round faced", &[("head/head-round", 0.8), ("head/head-fat-decr-incr", 0.3)]),
    ("oval face", &[("head/head-oval", 0.8)]),
    ("square face", &[("head/head-square", 0.8)]),
    ("rectangular face", &[("head/head-rectangular", 0.8)]),
    ("long face", &[("head/head-scale-vert-decr-incr", 0.5), ("head/head-rectangular", 0.3)]),
    ("heart shaped face", &[("head/head-invertedtriangular", 0.8)]),
    ("heart face", &[("head/head-invertedtriangular", 0.8)]),
    ("diamond face", &[("head/head-diamond", 0.8)]),
    ("triangular face", &[("head/head-triangular", 0.8)]),
    ("wide face", &[("head/head-scale-horiz-decr-incr", 0.5)]),
    ("broad face", &[("head/head-scale-horiz-decr-incr", 0.5)]),
    ("narrow face", &[("head/head-scale-horiz-decr-incr", -0.5)]),
    ("chubby face", &[("head/head-fat-decr-incr", 0.8)]),
    ("fat face", &[("head/head-fat-decr-incr", 0.8)]),
    ("full face", &[("head/head-fat-decr-incr", 0.6)]),
    ("thin face", &[("head/head-fat-decr-incr", -0.6)]),
    ("slim face", &[("head/head-fat-decr-incr", -0.6)]),
    (
        "big head",
        &[
            ("head/head-scale-horiz-decr-incr", 0.4),
            ("head/head-scale-vert-decr-incr", 0.4),
            ("head/head-scale-depth-decr-incr", 0.4),
        ],
    ),
    (
        "small head",
        &[
            ("head/head-scale-horiz-decr-incr", -0.4),
            ("head/head-scale-vert-decr-incr", -0.4),
            ("head/head-scale-depth-decr-incr", -0.4),
        ],
    ),
    // Neck.
    ("long neck", &[("neck/neck-scale-vert-decr-incr", 0.7)]),
    ("slender neck", &[("neck/neck-scale-vert-decr-incr", 0.4), ("neck/neck-scale-horiz-decr-incr", -0.5)]),
    ("swan neck", &[("neck/neck-scale-vert-decr-incr", 0.8), ("neck/neck-scale-horiz-decr-incr", -0.3)]),
    ("short neck", &[("neck/neck-scale-vert-decr-incr", -0.6)]),
    ("thick neck", &[("neck/neck-scale-horiz-decr-incr", 0.7), ("neck/neck-scale-depth-decr-incr", 0.5)]),
    ("bull neck", &[("neck/neck-scale-horiz-decr-incr", 0.9), ("neck/neck-scale-depth-decr-incr", 0.7)]),
    ("thin neck", &[("neck/neck-scale-horiz-decr-incr", -0.5), ("neck/neck-scale-depth-decr-incr", -0.4)]),
    // Whole-face character.
    (
        "delicate features",
        &[
            ("nose/nose-scale-horiz-decr-incr", -0.3),
            ("nose/nose-scale-vert-decr-incr", -0.2),
            ("chin/chin-width-decr-incr", -0.3),
            ("chin/chin-bones-decr-incr", -0.3),
            ("mouth/mouth-scale-horiz-decr-incr", -0.2),
            ("head/head-fat-decr-incr", -0.2),
        ],
    ),
    (
        "soft features",
        &[("chin/chin-bones-decr-incr", -0.4), ("cheek/cheek-volume-decr-incr", 0.3), ("head/head-round", 0.3)],
    ),
    (
        "fine features",
        &[
            ("nose/nose-scale-horiz-decr-incr", -0.3),
            ("chin/chin-width-decr-incr", -0.3),
            ("mouth/mouth-scale-horiz-decr-incr", -0.2),
        ],
    ),
    (
        "feminine features",
        &[
            ("chin/chin-bones-decr-incr", -0.4),
            ("chin/chin-width-decr-incr", -0.3),
            ("eyebrows/eyebrows-trans-backward-forward", -0.3),
        ],
    ),
    (
        "masculine features",
        &[
            ("chin/chin-bones-decr-incr", 0.5),
            ("eyebrows/eyebrows-trans-backward-forward", 0.4),
            ("nose/nose-scale-horiz-decr-incr", 0.2),
        ],
    ),
    (
        "rugged features",
        &[
            ("chin/chin-bones-decr-incr", 0.5),
            ("eyebrows/eyebrows-trans-backward-forward", 0.3),
            ("head/head-age-decr-incr", 0.2),
        ],
    ),
    (
        "chiseled features",
        &[("chin/chin-bones-decr-incr", 0.6), ("cheek/cheek-bones-decr-incr", 0.5), ("head/head-fat-decr-incr", -0.3)],
    ),
    ("rugged", &[("chin/chin-bones-decr-incr", 0.4), ("head/head-age-decr-incr", 0.2)]),
    ("delicate", &[("nose/nose-scale-horiz-decr-incr", -0.2), ("chin/chin-width-decr-incr", -0.2)]),
    // Skin ageing.
    ("deep wrinkles", &[("head/head-age-decr-incr", 1.0)]),
    ("wrinkles", &[("head/head-age-decr-incr", 0.8)]),
    ("wrinkled", &[("head/head-age-decr-incr", 0.8)]),
    ("wrinkly", &[("head/head-age-decr-incr", 0.8)]),
    ("weathered", &[("head/head-age-decr-incr", 0.5)]),
    ("smooth skin", &[("head/head-age-decr-incr", -0.5)]),
];

/// Build words: (phrase, weight macro, muscle macro).
const BUILD: &[(&str, Option<f32>, Option<f32>)] = &[
    ("very fat", Some(1.0), None),
    ("obese", Some(1.0), None),
    ("fat", Some(0.85), None),
    ("overweight", Some(0.85), None),
    ("chubby", Some(0.8), None),
    ("plump", Some(0.8), None),
    ("heavy", Some(0.8), None),
    ("heavyset", Some(0.8), None),
    ("stout", Some(0.75), Some(0.6)),
    ("portly", Some(0.8), None),
    ("chunky", Some(0.8), None),
    ("very thin", Some(0.0), None),
    ("skinny", Some(0.1), None),
    ("thin", Some(0.18), None),
    ("slim", Some(0.25), None),
    ("slender", Some(0.25), None),
    ("lean", Some(0.3), Some(0.6)),
    ("petite", Some(0.3), None),
    ("muscular", None, Some(0.9)),
    ("bodybuilder", Some(0.6), Some(1.0)),
    ("athletic", Some(0.4), Some(0.75)),
    ("buff", None, Some(0.85)),
    ("brawny", Some(0.6), Some(0.85)),
    ("burly", Some(0.7), Some(0.8)),
    ("strong", None, Some(0.75)),
    ("well built", None, Some(0.75)),
    ("frail", Some(0.15), Some(0.1)),
    ("weak", None, Some(0.2)),
];

/// Skin tone words: (phrase, tone shift).
const TONE: &[(&str, f32)] = &[
    ("very pale", 0.8),
    ("pale", 0.5),
    ("pale skinned", 0.5),
    ("fair skinned", 0.4),
    ("fair skin", 0.4),
    ("fair", 0.3),
    ("light skinned", 0.35),
    ("light skin", 0.35),
    ("porcelain", 0.6),
    ("tan", -0.3),
    ("tanned", -0.3),
    ("sun tanned", -0.35),
    ("olive skinned", -0.25),
    ("olive skin", -0.25),
    ("dark skinned", -0.6),
    ("dark skin", -0.6),
    ("brown skinned", -0.45),
    ("brown skin", -0.45),
    ("dark complexion", -0.6),
];

/// Facial hair words (recorded, not modelled).
const FACIAL_HAIR: &[&str] = &[
    "full beard",
    "long beard",
    "short beard",
    "gray beard",
    "grey beard",
    "white beard",
    "black beard",
    "brown beard",
    "red beard",
    "silver beard",
    "beard",
    "bearded",
    "goatee",
    "mustache",
    "moustache",
    "stubble",
    "sideburns",
    "five o'clock shadow",
];

/// Public figures in the paper's prompts and a few more: (name, gender, age, ethnicity).
/// An approximation of public appearance, used only to pick a generic parametric head.
const KNOWN_PEOPLE: &[(&str, f32, f32, [f32; 3])] = &[
    ("angelina jolie", 0.0, 45.0, [0.0, 0.0, 1.0]),
    ("beyonce", 0.0, 40.0, [0.8, 0.0, 0.2]),
    ("emma watson", 0.0, 30.0, [0.0, 0.0, 1.0]),
    ("lionel messi", 1.0, 35.0, [0.0, 0.05, 0.95]),
    ("michael jordan", 1.0, 55.0, [1.0, 0.0, 0.0]),
    ("morgan freeman", 1.0, 80.0, [1.0, 0.0, 0.0]),
    ("rihanna", 0.0, 33.0, [0.85, 0.0, 0.15]),
    ("taylor swift", 0.0, 32.0, [0.0, 0.0, 1.0]),
    ("barack obama", 1.0, 58.0, [0.5, 0.0, 0.5]),
    ("albert einstein", 1.0, 70.0, [0.0, 0.0, 1.0]),
    ("marilyn monroe", 0.0, 30.0, [0.0, 0.0, 1.0]),
    ("keanu reeves", 1.0, 55.0, [0.0, 0.15, 0.85]),
];

/// Every detail-modifier key the word rules can produce (the head crate checks them all
/// against MakeHuman's catalogue).
pub fn all_modifier_keys() -> Vec<&'static str> {
    let mut v: Vec<&str> = FEATURES.iter().flat_map(|(_, m)| m.iter().map(|(k, _)| *k)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

fn words_of(toks: &Tokens, r: &std::ops::Range<usize>) -> String {
    toks.words[r.clone()].iter().map(|t| t.text.as_str()).collect::<Vec<_>>().join(" ")
}

fn decide(d: &mut Vec<Decision>, words: &str, field: &str, value: String, rule: &str) {
    d.push(Decision { words: words.to_string(), field: field.to_string(), value, rule: rule.to_string() });
}

/// Phrases sorted longest (most words) first, keeping table order among equals.
fn longest_first<T: Copy>(table: &[(&'static str, T)]) -> Vec<(&'static str, T)> {
    let mut v = table.to_vec();
    v.sort_by_key(|(p, _)| std::cmp::Reverse(p.split([' ', '-']).count()));
    v
}

/// Takes every occurrence of each phrase, in prompt order: (token range, phrase, value).
fn take_all<T: Copy>(toks: &mut Tokens, table: &[(&'static str, T)]) -> Vec<(std::ops::Range<usize>, &'static str, T)> {
    let mut hits = Vec::new();
    for (p, v) in longest_first(table) {
        while let Some(r) = toks.take(p) {
            hits.push((r, p, v));
        }
    }
    hits.sort_by_key(|h| h.0.start);
    hits
}

fn set_ethnicity(spec: &mut HeadSpec, w: [f32; 3]) {
    spec.african = w[0];
    spec.asian = w[1];
    spec.caucasian = w[2];
}

fn fmt_eth(w: [f32; 3]) -> String {
    format!("african {:.2}, asian {:.2}, caucasian {:.2}", w[0], w[1], w[2])
}

/// Reads head words from `toks`, marking what it uses.
pub fn parse(toks: &mut Tokens, decisions: &mut Vec<Decision>) -> HeadSpec {
    let mut spec = HeadSpec::default();
    let mut gender: Option<f32> = None;
    let mut age: Option<(f32, bool)> = None; // (years, explicit age word)
    let mut ethnicity_set = false;

    // Rule 1: known people.
    for (name, g, a, eth) in KNOWN_PEOPLE {
        if let Some(r) = toks.take(name) {
            let w = words_of(toks, &r);
            gender = Some(*g);
            age = Some((*a, true));
            set_ethnicity(&mut spec, *eth);
            ethnicity_set = true;
            let rule = "known public figure: approximate public appearance (gender, age, ancestry) for a generic head";
            decide(decisions, &w, "head.gender", format!("{g}"), rule);
            decide(decisions, &w, "head.age_years", format!("{a}"), rule);
            decide(decisions, &w, "head.ethnicity", fmt_eth(*eth), rule);
        }
    }

    // Rule 2: colour word + person noun.
    for (colour, eth, tone) in COLOUR_ETHNICITY {
        for noun in PERSON_FOR_COLOUR {
            while let Some(r) = toks.find(&format!("{colour} {noun}")) {
                toks.words[r.start].used = true;
                set_ethnicity(&mut spec, *eth);
                ethnicity_set = true;
                spec.skin_tone = *tone;
                let w = words_of(toks, &r);
                decide(
                    decisions,
                    &w,
                    "head.ethnicity",
                    fmt_eth(*eth),
                    "a colour word before a person noun means ethnicity, not hair colour",
                );
            }
        }
    }

    // Rule 3: ethnicity and nationality words; the last one in the prompt wins.
    let eth_hits = take_all(toks, ETHNICITY);
    if let Some((r, p, w)) = eth_hits.last() {
        set_ethnicity(&mut spec, *w);
        ethnicity_set = true;
        let over: Vec<&str> = eth_hits[..eth_hits.len() - 1].iter().map(|h| h.1).collect();
        let rule = if over.is_empty() {
            "ethnicity word".to_string()
        } else {
            format!("last ethnicity word wins over {over:?}")
        };
        decide(decisions, &words_of(toks, r), "head.ethnicity", fmt_eth(*w), &rule);
        let _ = p;
    }
    for n in MIXED_NATIONALITIES {
        while let Some(r) = toks.take(n) {
            let rule = "nationality without a single ancestry: the ethnicity mix is kept";
            let value = if ethnicity_set { "unchanged".to_string() } else { fmt_eth([1.0 / 3.0; 3]) };
            decide(decisions, &words_of(toks, &r), "head.ethnicity", value, rule);
        }
    }

    // Rule 4: facial features.
    let mut mods: BTreeMap<String, f32> = BTreeMap::new();
    for (r, _, m) in take_all(toks, FEATURES) {
        let w = words_of(toks, &r);
        for (k, v) in m {
            if *v == 0.0 {
                continue;
            }
            let e = mods.entry(k.to_string()).or_default();
            *e = (*e + v).clamp(-1.0, 1.0);
            decide(
                decisions,
                &w,
                &format!("head.targets.{k}"),
                format!("{v:+.2} (total {:+.2})", *e),
                "facial feature phrase",
            );
        }
    }

    // Rule 5: facial hair.
    let fh: Vec<(&str, ())> = FACIAL_HAIR.iter().map(|p| (*p, ())).collect();
    let fh_hits = take_all(toks, &fh);
    if let Some((r, _, _)) = fh_hits.last() {
        let w = words_of(toks, r);
        spec.facial_hair = Some(w.clone());
        decide(
            decisions,
            &w,
            "head.facial_hair",
            w.clone(),
            "facial hair is recorded; the head has no facial hair geometry",
        );
    }

    // Rule 6: person nouns and age words.
    type GenderAge = (Option<f32>, Option<f32>);
    let nouns: Vec<(&str, GenderAge)> = PERSON_NOUNS.iter().map(|(p, g, a)| (*p, (*g, *a))).collect();
    for (r, _, (g, a)) in take_all(toks, &nouns) {
        let w = words_of(toks, &r);
        if let Some(g) = g {
            if gender.is_some_and(|old| old != g) {
                decide(decisions, &w, "head.gender", format!("{g}"), "person noun; the last one wins");
            } else {
                decide(decisions, &w, "head.gender", format!("{g}"), "person noun");
            }
            gender = Some(g);
        }
        if let Some(a) = a {
            if !age.is_some_and(|x| x.1) {
                age = Some((a, false));
                decide(decisions, &w, "head.age_years", format!("{a}"), "default age of this person noun");
            }
        }
    }
    if let Some((a, w)) = numeric_age(toks) {
        age = Some((a, true));
        decide(decisions, &w, "head.age_years", format!("{a}"), "age given in years");
    }
    for (r, _, a) in take_all(toks, AGE_WORDS) {
        let w = words_of(toks, &r);
        if age.is_some_and(|x| x.1) {
            decide(decisions, &w, "head.age_years", "unchanged".into(), "an earlier explicit age wins");
            continue;
        }
        age = Some((a, true));
        decide(decisions, &w, "head.age_years", format!("{a}"), "age word (beats a person noun's default)");
    }

    // Rule 7: build, tone.
    for (r, _, (wt, mu)) in take_all(toks, &BUILD.iter().map(|(p, w, m)| (*p, (*w, *m))).collect::<Vec<_>>()) {
        let w = words_of(toks, &r);
        if let Some(v) = wt {
            spec.weight = v;
            decide(decisions, &w, "head.weight", format!("{v}"), "build word (MakeHuman weight macro)");
            // MakeHuman's weight macro barely reaches the face (a few mm); a fuller or
            // leaner face comes from the head-fat detail target, scaled the same way.
            let fat = (1.2 * (v - 0.5)).clamp(-1.0, 1.0);
            if fat.abs() > 0.05 {
                let e = mods.entry("head/head-fat-decr-incr".to_string()).or_default();
                *e = (*e + fat).clamp(-1.0, 1.0);
                let rule = "build word also sets the face's fullness (the weight macro hardly moves the face)";
                decide(
                    decisions,
                    &w,
                    "head.targets.head/head-fat-decr-incr",
                    format!("{fat:+.2} (total {:+.2})", *e),
                    rule,
                );
            }
        }
        if let Some(v) = mu {
            spec.muscle = v;
            decide(decisions, &w, "head.muscle", format!("{v}"), "build word (MakeHuman muscle macro)");
        }
    }
    for (r, _, t) in take_all(toks, TONE) {
        spec.skin_tone = (spec.skin_tone + t).clamp(-1.0, 1.0);
        decide(decisions, &words_of(toks, &r), "head.skin_tone", format!("{:+.2}", spec.skin_tone), "skin tone word");
    }

    // Rule 8: defaults.
    match gender {
        Some(g) => spec.gender = g,
        None => decide(decisions, "(default)", "head.gender", "0.5".into(), "no gender word: androgynous midpoint"),
    }
    match age {
        Some((a, _)) => spec.age_years = a,
        None => decide(decisions, "(default)", "head.age_years", "25".into(), "no age word: young adult"),
    }
    if !ethnicity_set {
        decide(decisions, "(default)", "head.ethnicity", fmt_eth([1.0 / 3.0; 3]), "no ethnicity word: even mix");
    }
    // Wrinkles without an age word suggest an older person.
    if mods.get("head/head-age-decr-incr").is_some_and(|&v| v >= 0.8) && age.is_none() {
        spec.age_years = 65.0;
        decide(decisions, "wrinkles", "head.age_years", "65".into(), "wrinkles without an age word");
    }
    spec.targets = mods;
    spec
}

/// "30-year-old", "30 years old", "aged 30", "in his 40s", "40s" → years.
fn numeric_age(toks: &mut Tokens) -> Option<(f32, String)> {
    let n = toks.words.len();
    for i in 0..n {
        if toks.words[i].used {
            continue;
        }
        let t = toks.words[i].text.clone();
        // "30-year-old" is one token.
        let parts: Vec<&str> = t.split('-').collect();
        if parts.len() >= 2 && (parts[1] == "year" || parts[1] == "years") {
            if let Ok(v) = parts[0].parse::<f32>() {
                if (1.0..=90.0).contains(&v) {
                    toks.words[i].used = true;
                    return Some((v, t));
                }
            }
        }
        if let Some(dec) = t.strip_suffix('s').and_then(|d| d.parse::<u32>().ok()) {
            if dec % 10 == 0 && (10..=90).contains(&dec) {
                toks.words[i].used = true;
                return Some(((dec + 5) as f32, t));
            }
        }
        if let Ok(v) = t.parse::<f32>() {
            let next = toks.words.get(i + 1).map(|w| w.text.clone()).unwrap_or_default();
            let prev = if i > 0 { toks.words[i - 1].text.clone() } else { String::new() };
            if (1.0..=90.0).contains(&v) && (next.starts_with("year") || prev == "aged" || prev == "age") {
                toks.words[i].used = true;
                let mut w = t.clone();
                if next.starts_with("year") {
                    toks.words[i + 1].used = true;
                    w = format!("{t} {next}");
                    if toks.words.get(i + 2).is_some_and(|x| x.text == "old") {
                        toks.words[i + 2].used = true;
                        w.push_str(" old");
                    }
                }
                if prev == "aged" || prev == "age" {
                    toks.words[i - 1].used = true;
                }
                return Some((v, w));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_prompt;

    fn head(p: &str) -> (HeadSpec, Vec<String>) {
        let s = parse_prompt(p).unwrap();
        (s.head, s.ignored)
    }

    #[test]
    fn gender_age_and_ethnicity() {
        let (h, _) = head("A kind grandmother with big ears and a silver curly bob hairstyle.");
        assert_eq!(h.gender, 0.0);
        assert!(h.age_years >= 65.0);
        assert!(h.targets["ears/ear-scale-decr-incr"] > 0.5);
        let (h, _) = head("A confident black woman with a curly dark brown afro.");
        assert_eq!((h.gender, h.african), (0.0, 1.0));
        let (h, _) = head("A lively European boy with tousled light brown hair.");
        assert_eq!((h.gender, h.caucasian), (1.0, 1.0));
        assert!(h.age_years < 15.0);
        let (h, _) = head("A middle-aged Hispanic woman with a strong jawline");
        assert_eq!(h.age_years, 45.0);
        assert!(h.caucasian > 0.0 && h.asian > 0.0 && h.african > 0.0);
        assert!(h.targets["chin/chin-bones-decr-incr"] > 0.5);
        let (h, _) = head("a 40-year-old man");
        assert_eq!((h.age_years, h.gender), (40.0, 1.0));
        let (h, _) = head("a young grandmother");
        assert_eq!(h.age_years, 22.0, "explicit age word beats the noun's default");
    }

    #[test]
    fn feature_phrases_do_not_leak_into_build_or_hair() {
        let s =
            parse_prompt("An elderly Caucasian grandmother with thin lips and a straight, short silver bob.").unwrap();
        assert_eq!(s.head.weight, 0.5, "thin lips is not a thin person");
        assert!(s.head.targets["mouth/mouth-upperlip-volume-decr-incr"] < 0.0);
        let s = parse_prompt("A fat man").unwrap();
        assert!(s.head.weight > 0.8);
        let s = parse_prompt("A thin man with a sharp jawline").unwrap();
        assert!(s.head.weight < 0.3);
        assert!(s.head.targets["head/head-fat-decr-incr"] < 0.0);
    }

    #[test]
    fn unknown_words_are_listed_and_defaults_recorded() {
        let s = parse_prompt("A zorblax with glittering hair").unwrap();
        assert!(s.ignored.contains(&"zorblax".to_string()));
        assert!(s.decisions.iter().any(|d| d.words == "(default)" && d.field == "head.gender"));
        assert_eq!(s.head, HeadSpec { ..HeadSpec::default() });
    }

    #[test]
    fn known_people_and_beards() {
        let (h, _) = head("Morgan Freeman with a curly brown afro.");
        assert_eq!(h.gender, 1.0);
        assert!(h.age_years > 70.0 && h.african == 1.0);
        let s = parse_prompt("A strong American man with a gray beard and a curly silver haircut.").unwrap();
        assert_eq!(s.head.facial_hair.as_deref(), Some("gray beard"));
        assert!(s.head.muscle > 0.6);
        assert!(!s.ignored.contains(&"american".to_string()));
    }

    #[test]
    fn spec_json_round_trips_and_fills_defaults() {
        let h: HeadSpec =
            serde_json::from_str(r#"{"gender": 1.0, "targets": {"ears/ear-scale-decr-incr": 0.5}}"#).unwrap();
        assert_eq!(h.gender, 1.0);
        assert_eq!(h.age_years, 25.0);
        let back: HeadSpec = serde_json::from_str(&serde_json::to_string(&h).unwrap()).unwrap();
        assert_eq!(back, h);
        assert!(serde_json::from_str::<HeadSpec>(r#"{"gendr": 1.0}"#).is_err(), "typos are refused");
    }
}
