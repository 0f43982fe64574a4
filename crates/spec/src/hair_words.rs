//! Hair words → [`HairSpec`] (style, length, curliness, colour, volume, parting, fringe).
//! Owned by the hairstyle work (issue 4).
//!
//! # Rules, in the order they run
//!
//! 1. **Bald**: "bald", "shaved head", "hairless" or "no hair" means no hair; every other hair
//!    field keeps its default and the decision says so.
//! 2. **Belongs to another noun**: a hair adjective directly followed by a noun that is not
//!    hair ("gray *beard*", "black *woman*", "short *beard*", "thin *lips*", "long *neck*") is
//!    left alone: it describes that noun, not the hair.
//! 3. **Most specific wins**: phrases are matched longest first, so "honey blonde" is one colour
//!    and never "honey" + "blonde", and "tight curls" is one style, never "curly".
//!    A cut noun (afro, bob, mohawk, bun, ponytail, buzz cut, pixie, crew cut) is more specific
//!    than a styling adjective (spiky, tousled, slicked-back, side-swept, curly, wavy), so
//!    "spiky mohawk" is a mohawk.
//! 4. **Last mention wins**: between two phrases of the same rank for the same field
//!    ("straight ... curly", "black ... blonde"), the one later in the prompt is used, and the
//!    decision names the one it overrode.
//! 5. **Length is read relative to the cut**: each style allows a range of length classes;
//!    an explicit length outside that range is clamped ("short bob" is a chin-length bob).
//!    Without a style word the style follows from length and curliness
//!    ("long wavy hair" → long wavy; "medium-length straight hair" → shoulder-length).
//! 6. **Curl is set by the cut where the cut implies it**: afro and tight curls are
//!    coily-afro; otherwise an explicit curliness word wins over the style's default.
//! 7. **Defaults** come from context the head words left in the prompt: a woman/girl gets a
//!    shoulder-length cut, a man/boy a crew cut; an elderly person without a colour word
//!    gets grey hair, everyone else dark brown.

use crate::{head_words::HeadSpec, Decision, Tokens};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// A hairstyle the hair crate can grow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    Bald,
    BuzzCut,
    /// Crew cut / generic short men's cut.
    #[default]
    Crew,
    Spiky,
    Mohawk,
    SlickedBack,
    SideSwept,
    Tousled,
    Pixie,
    /// Cut straight around at chin / jaw height.
    Bob,
    ShoulderLength,
    LongStraight,
    LongWavy,
    /// Curly at any length (short / medium / long from the length class).
    Curly,
    TightCurls,
    Afro,
    Ponytail,
    Bun,
}

impl Style {
    /// Every style, in the order the style library lists them.
    pub const ALL: [Style; 18] = [
        Style::BuzzCut,
        Style::Crew,
        Style::Spiky,
        Style::Mohawk,
        Style::SlickedBack,
        Style::SideSwept,
        Style::Tousled,
        Style::Pixie,
        Style::Bob,
        Style::ShoulderLength,
        Style::LongStraight,
        Style::LongWavy,
        Style::Curly,
        Style::TightCurls,
        Style::Afro,
        Style::Ponytail,
        Style::Bun,
        Style::Bald,
    ];

    /// The snake_case name used in `spec.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Style::Bald => "bald",
            Style::BuzzCut => "buzz_cut",
            Style::Crew => "crew",
            Style::Spiky => "spiky",
            Style::Mohawk => "mohawk",
            Style::SlickedBack => "slicked_back",
            Style::SideSwept => "side_swept",
            Style::Tousled => "tousled",
            Style::Pixie => "pixie",
            Style::Bob => "bob",
            Style::ShoulderLength => "shoulder_length",
            Style::LongStraight => "long_straight",
            Style::LongWavy => "long_wavy",
            Style::Curly => "curly",
            Style::TightCurls => "tight_curls",
            Style::Afro => "afro",
            Style::Ponytail => "ponytail",
            Style::Bun => "bun",
        }
    }

    /// Parses [`name`](Self::name) back (also accepts hyphens).
    pub fn from_name(s: &str) -> Option<Style> {
        let s = s.replace('-', "_");
        Style::ALL.into_iter().find(|st| st.name() == s)
    }

    /// Length classes this cut can have (inclusive); explicit lengths are clamped into it.
    pub fn length_range(self) -> (LengthClass, LengthClass) {
        use LengthClass::*;
        match self {
            Style::Bald => (None, None),
            Style::BuzzCut => (Buzz, Buzz),
            Style::Crew | Style::Spiky | Style::Pixie => (Short, Short),
            Style::Mohawk | Style::SlickedBack | Style::SideSwept | Style::Tousled => (Short, Chin),
            Style::Bob => (Chin, Shoulder),
            Style::ShoulderLength => (Shoulder, Shoulder),
            Style::LongStraight | Style::LongWavy => (Long, Long),
            Style::Curly | Style::TightCurls | Style::Afro => (Short, Long),
            Style::Ponytail | Style::Bun => (Shoulder, Long),
        }
    }

    /// Length class when the prompt gives none. `female` is the context from the head words.
    pub fn default_length(self, female: bool) -> LengthClass {
        use LengthClass::*;
        match self {
            Style::Curly | Style::TightCurls => {
                if female {
                    Shoulder
                } else {
                    Short
                }
            }
            Style::Afro => Chin,
            Style::Bob => Chin,
            Style::Ponytail => Long,
            Style::Bun => Shoulder,
            other => other.length_range().0,
        }
    }

    /// Curliness when the prompt gives none.
    pub fn default_curliness(self) -> Curliness {
        match self {
            Style::BuzzCut | Style::SlickedBack | Style::LongStraight | Style::Mohawk => Curliness::Straight,
            Style::LongWavy => Curliness::Wavy,
            Style::Curly => Curliness::Curly,
            Style::TightCurls | Style::Afro => Curliness::CoilyAfro,
            _ => Curliness::Normal,
        }
    }

    /// True for cuts whose name fixes the curl (afro, tight curls).
    pub fn forces_curliness(self) -> bool {
        matches!(self, Style::Afro | Style::TightCurls)
    }
}

/// Hair length class. Metres are the polyline length of a strand (what `metrics.json`
/// measures), from root to tip along the hair; curly hair looks shorter than its length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LengthClass {
    /// No hair (bald).
    None,
    Buzz,
    #[default]
    Short,
    /// Chin / jaw length (a bob).
    Chin,
    /// Shoulder / medium length.
    Shoulder,
    Long,
}

impl LengthClass {
    /// Allowed range of the *mean* strand length in metres (inclusive).
    pub fn range_m(self) -> (f32, f32) {
        match self {
            LengthClass::None => (0.0, 0.0),
            LengthClass::Buzz => (0.004, 0.02),
            LengthClass::Short => (0.03, 0.10),
            LengthClass::Chin => (0.10, 0.22),
            LengthClass::Shoulder => (0.20, 0.34),
            LengthClass::Long => (0.34, 0.70),
        }
    }

    /// Typical length in metres.
    pub fn typical_m(self) -> f32 {
        match self {
            LengthClass::None => 0.0,
            LengthClass::Buzz => 0.01,
            LengthClass::Short => 0.06,
            LengthClass::Chin => 0.16,
            LengthClass::Shoulder => 0.27,
            LengthClass::Long => 0.46,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LengthClass::None => "none",
            LengthClass::Buzz => "buzz",
            LengthClass::Short => "short",
            LengthClass::Chin => "chin",
            LengthClass::Shoulder => "shoulder",
            LengthClass::Long => "long",
        }
    }
}

/// Curliness class, with the paper's mean-curvature targets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Curliness {
    Straight,
    #[default]
    Normal,
    Wavy,
    Curly,
    CoilyAfro,
}

impl Curliness {
    /// C_target of the paper's L_cur (mean of per-point curvature ‖o_j − o_{j−1}‖ at 100
    /// points per strand): straight 0.02, normal 0.05, wavy 0.1, curly / afro 0.2.
    pub fn c_target(self) -> f32 {
        match self {
            Curliness::Straight => 0.02,
            Curliness::Normal => 0.05,
            Curliness::Wavy => 0.1,
            Curliness::Curly | Curliness::CoilyAfro => 0.2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Curliness::Straight => "straight",
            Curliness::Normal => "normal",
            Curliness::Wavy => "wavy",
            Curliness::Curly => "curly",
            Curliness::CoilyAfro => "coily_afro",
        }
    }
}

/// Where the hair parts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parting {
    /// Parting on the avatar's left (+x side).
    Left,
    /// Parting on the avatar's right (−x side).
    Right,
    Centre,
    #[default]
    None,
}

/// Hair colour: display sRGB plus the parameters of Blender's Principled Hair BSDF in its
/// melanin parametrisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HairColor {
    /// Colour name as matched ("honey blonde", "jet-black", or "dark brown (default)").
    pub name: String,
    /// Display colour, sRGB in 0..1.
    pub srgb: [f32; 3],
    /// Melanin concentration, 0 (white) .. 1 (black).
    pub melanin: f32,
    /// Melanin redness (fraction of pheomelanin), 0 .. 1.
    pub melanin_redness: f32,
    /// Dye tint (sRGB) for dyed colours such as magenta; `None` for natural colours.
    pub tint_srgb: Option<[f32; 3]>,
}

impl HairColor {
    /// The display colour in linear RGB (what USD's `displayColor` expects).
    pub fn linear_rgb(&self) -> [f32; 3] {
        self.srgb.map(srgb_to_linear)
    }
}

impl Default for HairColor {
    fn default() -> Self {
        color_by_name("dark brown").expect("dark brown is in the table")
    }
}

/// sRGB transfer function, inverse (0..1 → linear 0..1).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The hair a prompt asks for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HairSpec {
    pub style: Style,
    pub length: LengthClass,
    /// Target mean strand length in metres (inside `length.range_m()`).
    pub length_m: f32,
    pub curliness: Curliness,
    /// The paper's C_target for `curliness` (0 when bald).
    pub c_target: f32,
    pub color: HairColor,
    /// Volume factor: 1 normal, > 1 voluminous, < 1 sleek / flat.
    pub volume: f32,
    /// Per-strand irregularity factor: 1 normal, > 1 messy / frizzy, < 1 silky / neat.
    pub frizz: f32,
    pub parting: Parting,
    /// Hair allowed over the forehead (bangs / fringe).
    pub fringe: bool,
    /// The groom composition the words asked for; `None` grows the library preset of
    /// `style` ([`crate::groom::groom_of`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groom: Option<crate::groom::Groom>,
}

impl Default for HairSpec {
    fn default() -> Self {
        HairSpec::base(Style::Crew)
    }
}

impl HairSpec {
    /// True when there is no hair to grow.
    pub fn is_bald(&self) -> bool {
        self.style == Style::Bald
    }

    /// The neutral starting point the parser refines: `style`'s length and curliness, no
    /// parting, no fringe, default colour.
    fn base(style: Style) -> HairSpec {
        let length = style.default_length(false);
        let curliness = style.default_curliness();
        HairSpec {
            style,
            length,
            length_m: length.typical_m(),
            curliness,
            c_target: curliness.c_target(),
            color: HairColor::default(),
            volume: 1.0,
            frizz: 1.0,
            parting: Parting::None,
            fringe: false,
            groom: None,
        }
    }

    /// A spec for `style` with that style's defaults (used by style sweeps and `styles`).
    pub fn for_style(style: Style) -> HairSpec {
        HairSpec {
            c_target: if style == Style::Bald { 0.0 } else { style.default_curliness().c_target() },
            parting: default_parting(style),
            volume: if style == Style::Afro { 1.3 } else { 1.0 },
            ..HairSpec::base(style)
        }
    }
}

/// Colour table: name, sRGB, melanin, melanin redness, dye tint.
/// Natural colours are placed on Blender's melanin scale (0 white … 1 black, redness =
/// pheomelanin share); dyed colours start from bleached hair (low melanin) and carry a tint.
/// One colour-table row: name, sRGB, melanin, melanin redness, dye tint.
type ColorRow = (&'static str, [f32; 3], f32, f32, Option<[f32; 3]>);

const COLORS: &[ColorRow] = &[
    ("jet black", [0.02, 0.02, 0.025], 1.0, 0.0, None),
    ("black", [0.05, 0.04, 0.035], 0.92, 0.05, None),
    ("dark brown", [0.20, 0.12, 0.07], 0.78, 0.25, None),
    ("chestnut brown", [0.42, 0.26, 0.15], 0.62, 0.65, None),
    ("chestnut", [0.42, 0.26, 0.15], 0.62, 0.65, None),
    ("light brown", [0.50, 0.35, 0.22], 0.48, 0.35, None),
    ("brown", [0.32, 0.20, 0.11], 0.65, 0.3, None),
    ("brunette", [0.30, 0.18, 0.10], 0.68, 0.3, None),
    ("auburn", [0.55, 0.22, 0.10], 0.55, 0.85, None),
    ("copper", [0.72, 0.36, 0.15], 0.42, 0.95, None),
    ("ginger", [0.74, 0.36, 0.14], 0.4, 1.0, None),
    ("red", [0.66, 0.24, 0.10], 0.45, 1.0, None),
    ("strawberry blonde", [0.85, 0.60, 0.42], 0.25, 0.75, None),
    ("honey blonde", [0.80, 0.58, 0.30], 0.3, 0.55, None),
    ("sandy blonde", [0.78, 0.66, 0.47], 0.28, 0.25, None),
    ("golden blonde", [0.86, 0.68, 0.36], 0.25, 0.5, None),
    ("dirty blonde", [0.62, 0.50, 0.33], 0.38, 0.3, None),
    ("platinum blonde", [0.92, 0.89, 0.80], 0.06, 0.1, None),
    ("platinum", [0.92, 0.89, 0.80], 0.06, 0.1, None),
    ("blonde", [0.84, 0.70, 0.45], 0.22, 0.35, None),
    ("blond", [0.84, 0.70, 0.45], 0.22, 0.35, None),
    ("silver", [0.78, 0.78, 0.80], 0.04, 0.0, Some([0.93, 0.95, 1.0])),
    ("gray", [0.56, 0.56, 0.56], 0.12, 0.0, None),
    ("grey", [0.56, 0.56, 0.56], 0.12, 0.0, None),
    ("salt and pepper", [0.40, 0.40, 0.40], 0.3, 0.05, None),
    ("white", [0.93, 0.93, 0.91], 0.0, 0.0, None),
    ("magenta", [0.78, 0.12, 0.52], 0.08, 0.2, Some([0.85, 0.05, 0.55])),
    ("pink", [0.95, 0.55, 0.70], 0.05, 0.2, Some([1.0, 0.50, 0.70])),
    ("purple", [0.45, 0.20, 0.60], 0.1, 0.1, Some([0.50, 0.15, 0.75])),
    ("violet", [0.50, 0.25, 0.70], 0.1, 0.1, Some([0.55, 0.20, 0.85])),
    ("blue", [0.15, 0.30, 0.75], 0.1, 0.0, Some([0.10, 0.30, 0.95])),
    ("teal", [0.10, 0.55, 0.55], 0.1, 0.0, Some([0.05, 0.65, 0.65])),
    ("green", [0.20, 0.60, 0.25], 0.1, 0.0, Some([0.15, 0.75, 0.20])),
    ("turquoise", [0.20, 0.75, 0.72], 0.08, 0.0, Some([0.15, 0.85, 0.80])),
    ("orange", [0.90, 0.45, 0.12], 0.15, 0.9, Some([1.0, 0.45, 0.05])),
];

/// Looks up a colour by name (space or hyphen separated, e.g. "jet-black").
pub fn color_by_name(name: &str) -> Option<HairColor> {
    let key = name.replace('-', " ").to_lowercase();
    COLORS.iter().find(|c| c.0 == key).map(|&(n, srgb, melanin, melanin_redness, tint)| HairColor {
        name: n.to_string(),
        srgb,
        melanin,
        melanin_redness,
        tint_srgb: tint,
    })
}

/// All colour names the parser knows.
pub fn color_names() -> impl Iterator<Item = &'static str> {
    COLORS.iter().map(|c| c.0)
}

/// Nouns that are not hair: an adjective right before one of them describes that noun.
const NON_HAIR_NOUNS: &[&str] = &[
    "beard",
    "beards",
    "moustache",
    "mustache",
    "goatee",
    "stubble",
    "eyes",
    "eye",
    "eyebrows",
    "brows",
    "lashes",
    "eyelashes",
    "skin",
    "lips",
    "lip",
    "nose",
    "ears",
    "ear",
    "neck",
    "face",
    "jaw",
    "chin",
    "forehead",
    "cheeks",
    "teeth",
    "man",
    "woman",
    "men",
    "women",
    "girl",
    "boy",
    "person",
    "guy",
    "lady",
    "gentleman",
    "grandmother",
    "grandfather",
    "grandma",
    "grandpa",
    "child",
    "kid",
    "baby",
    "people",
    "shirt",
    "t-shirt",
    "dress",
    "suit",
    "jacket",
    "coat",
    "hat",
    "cap",
    "scarf",
    "background",
    "glasses",
    "sweater",
    "hoodie",
    "tie",
    "legs",
    "arms",
    "hands",
    "body",
    "build",
    "features",
];

/// Words that make the hair words' context female (seen whether or not the head rules used them).
const FEMALE_WORDS: &[&str] = &[
    "woman",
    "women",
    "girl",
    "lady",
    "grandmother",
    "grandma",
    "she",
    "her",
    "female",
    "mother",
    "queen",
    "actress",
    "princess",
    "wife",
    "daughter",
    "sister",
    "angelina",
    "jolie",
    "beyonce",
    "rihanna",
    "emma",
    "taylor",
    "swift",
    "scarlett",
    "marilyn",
    "audrey",
];
const ELDERLY_WORDS: &[&str] =
    &["elderly", "old", "grandmother", "grandfather", "grandma", "grandpa", "aged", "senior", "wrinkled", "wrinkles"];

/// A phrase match: token range plus the table value.
pub(crate) struct Hit<T> {
    pub(crate) range: Range<usize>,
    pub(crate) phrase: &'static str,
    pub(crate) value: T,
}

/// All clean, unused, non-overlapping occurrences of `phrase`, skipping ones followed by a
/// non-hair noun (rule 2).
fn find_all(toks: &Tokens, phrase: &str, owner_rule: bool) -> Vec<Range<usize>> {
    let want: Vec<&str> = phrase.split([' ', '-']).filter(|s| !s.is_empty()).collect();
    let mut sub: Vec<(usize, &str)> = Vec::new();
    for (i, t) in toks.words.iter().enumerate() {
        for part in t.text.split('-').filter(|s| !s.is_empty()) {
            sub.push((i, part));
        }
    }
    let mut out = Vec::new();
    if want.is_empty() || sub.len() < want.len() {
        return out;
    }
    let mut start = 0;
    while start + want.len() <= sub.len() {
        let window = &sub[start..start + want.len()];
        let first = window[0].0;
        let last = window[window.len() - 1].0;
        let clean_start = start == 0 || sub[start - 1].0 != first;
        let clean_end = start + want.len() == sub.len() || sub[start + want.len()].0 != last;
        let same = window.iter().zip(&want).all(|((_, s), w)| s == w);
        if same && clean_start && clean_end && toks.words[first..=last].iter().all(|t| !t.used) {
            let next = toks.words.get(last + 1).map(|t| t.text.as_str());
            let owned_by_other_noun = owner_rule && next.is_some_and(|n| NON_HAIR_NOUNS.contains(&n));
            if !owned_by_other_noun {
                out.push(first..last + 1);
            }
            start += want.len();
        } else {
            start += 1;
        }
    }
    out
}

/// Matches every phrase of `table` (longest first, rule 3), consumes the matches and returns
/// them sorted by position. Adjective tables obey rule 2 (see [`take_nouns`] for the rest).
pub(crate) fn take_all<T: Copy>(toks: &mut Tokens, table: &[(&'static str, T)]) -> Vec<Hit<T>> {
    take_impl(toks, table, true)
}

/// Like [`take_all`] for words that are never another noun's adjective ("hair", "bald").
pub(crate) fn take_nouns<T: Copy>(toks: &mut Tokens, table: &[(&'static str, T)]) -> Vec<Hit<T>> {
    take_impl(toks, table, false)
}

fn take_impl<T: Copy>(toks: &mut Tokens, table: &[(&'static str, T)], owner_rule: bool) -> Vec<Hit<T>> {
    let mut order: Vec<usize> = (0..table.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(table[i].0.split([' ', '-']).count()), i));
    let mut hits = Vec::new();
    for i in order {
        let (phrase, value) = table[i];
        for r in find_all(toks, phrase, owner_rule) {
            for t in &mut toks.words[r.clone()] {
                t.used = true;
            }
            hits.push(Hit { range: r, phrase, value });
        }
    }
    hits.sort_by_key(|h| h.range.start);
    hits
}

pub(crate) fn words_of(toks: &Tokens, r: &Range<usize>) -> String {
    toks.words[r.clone()].iter().map(|t| t.text.as_str()).collect::<Vec<_>>().join(" ")
}

pub(crate) fn decide(
    decisions: &mut Vec<Decision>,
    words: impl Into<String>,
    field: &str,
    value: impl Into<String>,
    rule: &str,
) {
    decisions.push(Decision { words: words.into(), field: field.to_string(), value: value.into(), rule: rule.into() });
}

/// Picks the last hit (rule 4) and records it, naming the hits it overrode.
fn last_wins<T: Copy>(
    toks: &Tokens,
    hits: &[Hit<T>],
    field: &str,
    show: impl Fn(T) -> String,
    decisions: &mut Vec<Decision>,
) -> Option<T> {
    let last = hits.last()?;
    let overridden: Vec<String> = hits[..hits.len() - 1].iter().map(|h| format!("\"{}\"", h.phrase)).collect();
    let rule = if overridden.is_empty() {
        "named in the prompt".to_string()
    } else {
        format!("last mention wins over {}", overridden.join(", "))
    };
    decide(decisions, words_of(toks, &last.range), field, show(last.value), &rule);
    Some(last.value)
}

#[derive(Clone, Copy, PartialEq)]
enum Vol {
    Big,
    Flat,
}

/// Reads hair words from `toks`, marking what it uses. `head` gives context; the gender and
/// age context is read from the prompt's words (used or not) so it works whatever the head
/// rules consumed.
pub fn parse(toks: &mut Tokens, _head: &HeadSpec, decisions: &mut Vec<Decision>) -> HairSpec {
    let female = FEMALE_WORDS.iter().any(|w| toks.contains(w));
    let elderly = ELDERLY_WORDS.iter().any(|w| toks.contains(w));

    // Hairstyle words (cuts, fringes, curl types, hairlines) first: "bald fade" and "bald
    // on top" are cuts, not rule 1.
    let style_hits = crate::style_words::take(toks);

    // Rule 1: bald.
    let bald = take_nouns(
        toks,
        &[("bald", ()), ("bald head", ()), ("shaved head", ()), ("hairless", ()), ("no hair", ()), ("shaven head", ())],
    );
    if let Some(b) = bald.last() {
        let spec = HairSpec {
            style: Style::Bald,
            length: LengthClass::None,
            length_m: 0.0,
            c_target: 0.0,
            ..HairSpec::default()
        };
        decide(decisions, words_of(toks, &b.range), "hair.style", "bald", "bald means no hair");
        // Contradictions ("bald with a ponytail"): bald wins over every other hair word;
        // each is recorded as overridden rather than left in `ignored`.
        let styles = take_all(toks, NOUNS).into_iter().chain(take_all(toks, ADJECTIVES)).map(|h| h.range);
        let mut overridden: Vec<Range<usize>> = style_hits.iter().map(|h| h.range.clone()).chain(styles).collect();
        overridden.sort_by_key(|r| r.start);
        for r in overridden {
            decide(decisions, words_of(toks, &r), "hair.style", "(not used)", "bald wins over every other hair word");
        }
        return spec;
    }

    // Styles. Cut nouns outrank styling adjectives (rule 3).
    const NOUNS: &[(&str, Style)] = &[
        ("buzz cut", Style::BuzzCut),
        ("buzzcut", Style::BuzzCut),
        ("buzz", Style::BuzzCut),
        ("buzzed", Style::BuzzCut),
        ("crew cut", Style::Crew),
        ("crewcut", Style::Crew),
        ("crew", Style::Crew),
        ("mohawk", Style::Mohawk),
        ("mohican", Style::Mohawk),
        ("pixie", Style::Pixie),
        ("pixie cut", Style::Pixie),
        ("bob", Style::Bob),
        ("lob", Style::Bob),
        ("afro", Style::Afro),
        ("fro", Style::Afro),
        ("ponytail", Style::Ponytail),
        ("high ponytail", Style::Ponytail),
        ("low ponytail", Style::Ponytail),
        ("pony tail", Style::Ponytail),
        ("bun", Style::Bun),
        ("top knot", Style::Bun),
        ("topknot", Style::Bun),
        ("chignon", Style::Bun),
        ("tight curls", Style::TightCurls),
        ("tight curly", Style::TightCurls),
        ("tightly curled", Style::TightCurls),
        ("coils", Style::TightCurls),
        ("ringlets", Style::TightCurls),
    ];
    const ADJECTIVES: &[(&str, Style)] = &[
        ("spiky", Style::Spiky),
        ("spiked", Style::Spiky),
        ("spikes", Style::Spiky),
        ("slicked back", Style::SlickedBack),
        ("slicked", Style::SlickedBack),
        ("combed back", Style::SlickedBack),
        ("swept back", Style::SlickedBack),
        ("side swept", Style::SideSwept),
        ("side parted", Style::SideSwept),
        ("swept", Style::SideSwept),
        ("tousled", Style::Tousled),
        ("messy", Style::Tousled),
        ("shaggy", Style::Tousled),
        ("disheveled", Style::Tousled),
        ("dishevelled", Style::Tousled),
        ("curls", Style::Curly),
    ];
    let nouns = take_all(toks, NOUNS);
    let adjectives = take_all(toks, ADJECTIVES);

    // Hair nouns carry no value but are hair words, never "ignored" (after the
    // cut nouns, so "buzz cut" is one phrase).
    let _ = take_nouns(
        toks,
        &[
            ("hair", ()),
            ("haircut", ()),
            ("hairstyle", ()),
            ("hairdo", ()),
            ("locks", ()),
            ("cut", ()),
            ("style", ()),
            ("classic", ()),
            ("dyed", ()),
        ],
    );

    // Curliness words (the style may still override, rule 6).
    const CURL: &[(&str, Curliness)] = &[
        ("straight", Curliness::Straight),
        ("sleek", Curliness::Straight),
        ("pin straight", Curliness::Straight),
        ("wavy", Curliness::Wavy),
        ("waves", Curliness::Wavy),
        ("wave", Curliness::Wavy),
        ("beach waves", Curliness::Wavy),
        ("curly", Curliness::Curly),
        ("curled", Curliness::Curly),
        ("coily", Curliness::CoilyAfro),
        ("kinky", Curliness::CoilyAfro),
        ("frizzy curls", Curliness::CoilyAfro),
    ];
    let curl_hits = take_all(toks, CURL);
    let sleek = curl_hits.iter().any(|h| h.phrase == "sleek");

    // Lengths.
    const LENGTH: &[(&str, (LengthClass, f32))] = &[
        ("very short", (LengthClass::Short, 0.85)),
        ("short", (LengthClass::Short, 1.0)),
        ("cropped", (LengthClass::Short, 0.8)),
        ("close cropped", (LengthClass::Buzz, 1.0)),
        ("shaved", (LengthClass::Buzz, 0.7)),
        ("chin length", (LengthClass::Chin, 1.0)),
        ("jaw length", (LengthClass::Chin, 1.0)),
        ("medium length", (LengthClass::Shoulder, 1.0)),
        ("mid length", (LengthClass::Shoulder, 1.0)),
        ("medium", (LengthClass::Shoulder, 1.0)),
        ("shoulder length", (LengthClass::Shoulder, 1.0)),
        ("long", (LengthClass::Long, 1.0)),
        ("very long", (LengthClass::Long, 1.3)),
        ("waist length", (LengthClass::Long, 1.45)),
    ];
    let length_hits = take_all(toks, LENGTH);

    // Colours (compound names first by rule 3).
    let color_table: Vec<(&'static str, &'static str)> = COLORS.iter().map(|c| (c.0, c.0)).collect();
    let color_hits = take_all(toks, &color_table);

    // Volume, finish, parting, fringe.
    const VOLUME: &[(&str, Vol)] = &[
        ("voluminous", Vol::Big),
        ("big", Vol::Big),
        ("full", Vol::Big),
        ("thick", Vol::Big),
        ("bouncy", Vol::Big),
        ("fluffy", Vol::Big),
        ("puffy", Vol::Big),
        ("flat", Vol::Flat),
        ("thin", Vol::Flat),
        ("fine", Vol::Flat),
    ];
    let volume_hits = take_all(toks, VOLUME);
    const FINISH: &[(&str, f32)] = &[
        ("silky", 0.5),
        ("smooth", 0.5),
        ("neat", 0.6),
        ("neatly trimmed", 0.5),
        ("trimmed", 0.6),
        ("glossy", 0.6),
        ("shiny", 0.6),
        ("frizzy", 1.8),
        ("unkempt", 1.8),
        ("wild", 1.8),
    ];
    let finish_hits = take_all(toks, FINISH);
    const PARTING: &[(&str, Parting)] = &[
        ("left part", Parting::Left),
        ("left parting", Parting::Left),
        ("left parted", Parting::Left),
        ("right part", Parting::Right),
        ("right parting", Parting::Right),
        ("right parted", Parting::Right),
        ("middle part", Parting::Centre),
        ("middle parting", Parting::Centre),
        ("center part", Parting::Centre),
        ("centre part", Parting::Centre),
        ("center parting", Parting::Centre),
        ("centre parting", Parting::Centre),
        ("centre parted", Parting::Centre),
        ("center parted", Parting::Centre),
        ("side part", Parting::Left),
        ("side parting", Parting::Left),
        ("no part", Parting::None),
        ("no parting", Parting::None),
    ];
    let parting_hits = take_all(toks, PARTING);
    let fringe_hits = take_all(
        toks,
        &[
            ("bangs", true),
            ("fringe", true),
            ("curtain bangs", true),
            ("blunt bangs", true),
            ("no bangs", false),
            ("no fringe", false),
        ],
    );

    // ---- Resolve the style (rules 3-5).
    let explicit_len = last_wins(toks, &length_hits, "hair.length", |(c, _)| c.name().to_string(), decisions);
    let explicit_curl =
        last_wins(toks, &curl_hits, "hair.curliness", |c| c.name().to_string(), decisions).or_else(|| {
            let (c, phrase) = crate::style_words::implied_curl(&style_hits)?;
            decide(decisions, phrase, "hair.curliness", c.name(), "the curl type names the curliness");
            Some(c)
        });
    let style = if let Some(s) = last_wins(toks, &nouns, "hair.style", |s| s.name().to_string(), decisions) {
        if let Some(a) = adjectives.last() {
            decide(
                decisions,
                words_of(toks, &a.range),
                "hair.style",
                format!("(not {})", a.value.name()),
                "a cut noun is more specific than a styling adjective",
            );
        }
        s
    } else if let Some(s) = last_wins(toks, &adjectives, "hair.style", |s| s.name().to_string(), decisions) {
        s
    } else if let Some((s, phrase)) = crate::style_words::base_style(&style_hits, female) {
        decide(decisions, phrase, "hair.style", s.name(), "the cut word starts from this preset");
        s
    } else {
        // No style word: from length and curliness (rule 5), else the defaults (rule 7).
        let by_len = explicit_len.map(|(c, _)| c);
        let curl = explicit_curl.unwrap_or(Curliness::Normal);
        let (s, why) = match (by_len, curl) {
            (_, Curliness::CoilyAfro) => (Style::TightCurls, "coily hair without a cut word"),
            (Some(LengthClass::Long), Curliness::Wavy) => (Style::LongWavy, "long + wavy"),
            (_, Curliness::Curly) => (Style::Curly, "curly hair without a cut word"),
            (Some(LengthClass::Long), _) => (Style::LongStraight, "long, not wavy or curly"),
            (Some(LengthClass::Shoulder), _) => (Style::ShoulderLength, "shoulder / medium length"),
            (Some(LengthClass::Chin), _) => (Style::Bob, "chin length"),
            (Some(LengthClass::Buzz), _) => (Style::BuzzCut, "buzz length"),
            (Some(_), _) => (Style::Crew, "short without a cut word"),
            (None, Curliness::Wavy) if female => (Style::LongWavy, "wavy, woman/girl in the prompt"),
            (None, _) if female => (Style::ShoulderLength, "default for a woman/girl"),
            (None, _) => (Style::Crew, "default for a man/boy or unknown"),
        };
        decide(decisions, "(default)", "hair.style", s.name(), why);
        s
    };

    // ---- Length, clamped into the style's range (rule 5).
    let (lo, hi) = style.length_range();
    let explicit_len = explicit_len.or_else(|| {
        let c = crate::style_words::implied_length(&style_hits)?;
        decide(decisions, "(cut word)", "hair.length", c.name(), "the cut word implies this length");
        Some((c, 1.0))
    });
    let (length, length_scale) = match explicit_len {
        Some((c, scale)) => {
            let clamped = c.clamp(lo, hi);
            if clamped != c {
                decide(
                    decisions,
                    c.name(),
                    "hair.length",
                    clamped.name(),
                    &format!("a {} is {}..{} long; clamped", style.name(), lo.name(), hi.name()),
                );
            }
            (clamped, if clamped == c { scale } else { 1.0 })
        }
        None => {
            let d = style.default_length(female);
            decide(decisions, "(default)", "hair.length", d.name(), &format!("default length of {}", style.name()));
            (d, 1.0)
        }
    };
    let (rlo, rhi) = length.range_m();
    let length_m = (length.typical_m() * length_scale).clamp(rlo, rhi);

    // ---- Curliness (rule 6).
    let curliness = if style.forces_curliness() {
        let c = style.default_curliness();
        if explicit_curl.is_some_and(|e| e != c) {
            decide(decisions, style.name(), "hair.curliness", c.name(), "the cut fixes the curl (afro / tight curls)");
        }
        c
    } else if let Some(c) = explicit_curl {
        c
    } else {
        let c = style.default_curliness();
        decide(decisions, "(default)", "hair.curliness", c.name(), &format!("default curl of {}", style.name()));
        c
    };

    // ---- Colour.
    let color = match last_wins(toks, &color_hits, "hair.color", |n| n.to_string(), decisions) {
        Some(name) => color_by_name(name).expect("table name"),
        None => {
            let (name, why) = if elderly {
                ("gray", "elderly person without a colour word")
            } else {
                ("dark brown", "no colour word")
            };
            decide(decisions, "(default)", "hair.color", name, why);
            color_by_name(name).expect("table name")
        }
    };

    // ---- Volume / frizz.
    let mut volume = if style == Style::Afro { 1.3 } else { 1.0 };
    if let Some(v) =
        last_wins(toks, &volume_hits, "hair.volume", |v| if v == Vol::Big { "1.4" } else { "0.7" }.into(), decisions)
    {
        volume = if v == Vol::Big { volume * 1.4 } else { volume * 0.7 };
    } else if sleek {
        volume = 0.8;
        decide(decisions, "sleek", "hair.volume", "0.8", "sleek hair lies flat");
    }
    let mut frizz = 1.0;
    if let Some(f) = last_wins(toks, &finish_hits, "hair.frizz", |f| format!("{f}"), decisions) {
        frizz = f;
    } else if sleek {
        frizz = 0.5;
    }
    if style == Style::Tousled {
        frizz *= 1.6;
    }

    // ---- Parting and fringe.
    let parting = match last_wins(toks, &parting_hits, "hair.parting", |p| format!("{p:?}").to_lowercase(), decisions) {
        Some(p) => p,
        None => default_parting(style),
    };
    let fringe = match last_wins(toks, &fringe_hits, "hair.fringe", |f| f.to_string(), decisions) {
        Some(f) => f,
        None => matches!(style, Style::Pixie),
    };

    let mut spec = HairSpec {
        style,
        length,
        length_m,
        curliness,
        c_target: curliness.c_target(),
        color,
        volume,
        frizz,
        parting,
        fringe,
        groom: None,
    };
    // Hairstyle words edit the style's composition.
    crate::style_words::apply(toks, &mut spec, &style_hits, decisions);
    spec
}

/// The parting a style has when the prompt names none.
pub fn default_parting(style: Style) -> Parting {
    match style {
        Style::SideSwept | Style::Crew | Style::Pixie => Parting::Left,
        Style::ShoulderLength | Style::LongStraight | Style::LongWavy | Style::Bob => Parting::Centre,
        _ => Parting::None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hair(prompt: &str) -> HairSpec {
        crate::parse_prompt(prompt).unwrap().hair
    }

    #[test]
    fn adjective_before_other_noun_is_not_hair() {
        let h = hair("A strong American man with a gray beard and a curly silver haircut.");
        assert_eq!(h.color.name, "silver");
        let h = hair("A confident black woman with a curly dark brown afro.");
        assert_eq!(h.color.name, "dark brown");
    }

    #[test]
    fn compound_colour_beats_simple() {
        assert_eq!(hair("honey blonde hair").color.name, "honey blonde");
        assert_eq!(hair("jet-black hair").color.name, "jet black");
        assert_eq!(hair("jet black hair").color.name, "jet black");
    }

    #[test]
    fn srgb_linear_endpoints() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
