//! Hairstyle words → edits of the groom composition: cuts and length fields (fades,
//! undercuts, mullets, bowls, layers, shags), fringes, curl types and hairlines, after
//! `/work/shared/HAIR_WORDS.md` (what a hairdresser builds for each word).
//!
//! [`take`] consumes the words (before the general hair words see them); [`base_style`]
//! says which library preset a cut word starts from when the prompt names no style;
//! [`apply`] edits the preset's composition, recording one decision per word.
//!
//! # Rules
//!
//! - Words compose: each edits its own part of the composition (a fade edits the length
//!   field, a fringe adds a fringe operator, "curly" sets the curl), so "curly top with a
//!   skin fade and curtain bangs" is all three.
//! - Two words for the same part: the last one wins, and the decision names the other
//!   (the general rule 4 of [`crate::hair_words`]).
//! - A cut word that needs a length gets it where the prompt gave none (a mullet is short
//!   at the front, long at the nape; a bowl is one length at the brows).

use crate::groom::*;
use crate::hair_words::{decide, take_all, take_nouns, words_of, Curliness, HairSpec, Hit, LengthClass, Style};
use crate::{Decision, Tokens};

/// One hairstyle word's meaning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Word {
    /// Fade with the band's lower and upper edge (heights above the ear line, skull radii)
    /// and the bottom guard (metres).
    Fade {
        lo: f32,
        hi: f32,
        bottom: f32,
    },
    /// Only sideburns and neckline graded.
    Taper,
    Undercut,
    Mullet,
    Bowl,
    Caesar,
    FrenchCrop,
    Quiff,
    Pompadour,
    HighTop,
    CombOver,
    Shag,
    WolfCut,
    Layers,
    Feathered,
    Asymmetric,
    ALine,
    Blunt,
    Textured,
    Fringe(FringeKind, f32),
    /// Curl type: the curliness class and the curl's radius (metres) and roundness.
    CurlType(Curliness, f32, f32),
    Ringlets,
    Receding,
    WidowsPeak,
    ThinningCrown,
    Horseshoe,
    /// A clipper guard number, metres.
    Guard(f32),
}

const WORDS: &[(&str, Word)] = &[
    ("skin fade", Word::Fade { lo: -0.1, hi: 0.55, bottom: 0.0005 }),
    ("bald fade", Word::Fade { lo: -0.1, hi: 0.55, bottom: 0.0005 }),
    ("low fade", Word::Fade { lo: -0.1, hi: 0.3, bottom: 0.0015 }),
    ("mid fade", Word::Fade { lo: 0.0, hi: 0.55, bottom: 0.0015 }),
    ("high fade", Word::Fade { lo: 0.2, hi: 0.85, bottom: 0.0015 }),
    ("drop fade", Word::Fade { lo: -0.15, hi: 0.45, bottom: 0.0015 }),
    ("burst fade", Word::Fade { lo: -0.1, hi: 0.4, bottom: 0.0015 }),
    ("fade", Word::Fade { lo: 0.0, hi: 0.55, bottom: 0.0015 }),
    ("faded sides", Word::Fade { lo: 0.0, hi: 0.55, bottom: 0.0015 }),
    ("taper", Word::Taper),
    ("tapered", Word::Taper),
    ("undercut", Word::Undercut),
    ("disconnected undercut", Word::Undercut),
    ("shaved sides", Word::Undercut),
    ("mullet", Word::Mullet),
    ("bowl cut", Word::Bowl),
    ("bowl", Word::Bowl),
    ("caesar", Word::Caesar),
    ("caesar cut", Word::Caesar),
    ("french crop", Word::FrenchCrop),
    ("crop", Word::FrenchCrop),
    ("textured crop", Word::FrenchCrop),
    ("quiff", Word::Quiff),
    ("pompadour", Word::Pompadour),
    ("high top", Word::HighTop),
    ("hi top", Word::HighTop),
    ("flat top", Word::HighTop),
    ("comb over", Word::CombOver),
    ("shag", Word::Shag),
    ("shag cut", Word::Shag),
    ("wolf cut", Word::WolfCut),
    ("layers", Word::Layers),
    ("layered", Word::Layers),
    ("feathered", Word::Feathered),
    ("asymmetric", Word::Asymmetric),
    ("asymmetrical", Word::Asymmetric),
    ("a line", Word::ALine),
    ("inverted", Word::ALine),
    ("blunt", Word::Blunt),
    ("blunt cut", Word::Blunt),
    ("textured", Word::Textured),
    ("choppy", Word::Textured),
    ("blunt bangs", Word::Fringe(FringeKind::Blunt, 0.018)),
    ("blunt fringe", Word::Fringe(FringeKind::Blunt, 0.018)),
    ("baby bangs", Word::Fringe(FringeKind::Blunt, 0.038)),
    ("micro bangs", Word::Fringe(FringeKind::Blunt, 0.042)),
    ("curtain bangs", Word::Fringe(FringeKind::Curtain, 0.018)),
    ("curtain fringe", Word::Fringe(FringeKind::Curtain, 0.018)),
    ("side swept bangs", Word::Fringe(FringeKind::SideSwept, 0.018)),
    ("side bangs", Word::Fringe(FringeKind::SideSwept, 0.018)),
    ("side fringe", Word::Fringe(FringeKind::SideSwept, 0.018)),
    ("side swept fringe", Word::Fringe(FringeKind::SideSwept, 0.018)),
    ("wispy bangs", Word::Fringe(FringeKind::Wispy, 0.02)),
    ("wispy fringe", Word::Fringe(FringeKind::Wispy, 0.02)),
    ("birkin bangs", Word::Fringe(FringeKind::Curtain, 0.008)),
    ("2a", Word::CurlType(Curliness::Wavy, 0.014, 0.3)),
    ("2b", Word::CurlType(Curliness::Wavy, 0.012, 0.4)),
    ("2c", Word::CurlType(Curliness::Wavy, 0.010, 0.5)),
    ("3a", Word::CurlType(Curliness::Curly, 0.010, 0.85)),
    ("3b", Word::CurlType(Curliness::Curly, 0.008, 0.9)),
    ("3c", Word::CurlType(Curliness::Curly, 0.006, 0.95)),
    ("4a", Word::CurlType(Curliness::CoilyAfro, 0.004, 1.0)),
    ("4b", Word::CurlType(Curliness::CoilyAfro, 0.0032, 0.7)),
    ("4c", Word::CurlType(Curliness::CoilyAfro, 0.0025, 0.5)),
    ("beach waves", Word::CurlType(Curliness::Wavy, 0.014, 0.35)),
    ("finger waves", Word::CurlType(Curliness::Wavy, 0.008, 0.1)),
    ("loose curls", Word::CurlType(Curliness::Curly, 0.011, 0.85)),
    ("corkscrew curls", Word::CurlType(Curliness::Curly, 0.005, 1.0)),
    ("corkscrew", Word::CurlType(Curliness::Curly, 0.005, 1.0)),
    ("perm", Word::CurlType(Curliness::Curly, 0.007, 0.9)),
    ("permed", Word::CurlType(Curliness::Curly, 0.007, 0.9)),
    ("ringlets", Word::Ringlets),
    ("ringlet curls", Word::Ringlets),
    ("spiral curls", Word::Ringlets),
    ("spirals", Word::Ringlets),
    ("number 1", Word::Guard(0.003)),
    ("number 2", Word::Guard(0.006)),
    ("number 3", Word::Guard(0.010)),
    ("number 4", Word::Guard(0.013)),
    ("number 8", Word::Guard(0.025)),
];

/// Hairline words: they describe the person as much as the hair ("a balding man"), so
/// they are read even right before a person noun.
const HAIRLINE_WORDS: &[(&str, Word)] = &[
    ("receding hairline", Word::Receding),
    ("receding", Word::Receding),
    ("widow s peak", Word::WidowsPeak),
    ("widows peak", Word::WidowsPeak),
    ("thinning crown", Word::ThinningCrown),
    ("thinning hair", Word::ThinningCrown),
    ("thinning", Word::ThinningCrown),
    ("balding", Word::Horseshoe),
    ("bald on top", Word::Horseshoe),
    ("bald spot", Word::ThinningCrown),
];

/// The style words of the prompt, consumed, in prompt order.
pub(crate) fn take(toks: &mut Tokens) -> Vec<Hit<Word>> {
    let mut hits = take_nouns(toks, HAIRLINE_WORDS);
    hits.extend(take_all(toks, WORDS));
    hits.sort_by_key(|h| h.range.start);
    hits
}

/// The preset a cut word starts from when the prompt names no style (the last such word).
pub(crate) fn base_style(hits: &[Hit<Word>], female: bool) -> Option<(Style, &'static str)> {
    hits.iter().rev().find_map(|h| {
        let s = match h.value {
            Word::Fade { .. } | Word::Taper | Word::Caesar | Word::FrenchCrop | Word::HighTop => Style::Crew,
            Word::Undercut | Word::Quiff | Word::Pompadour | Word::CombOver => Style::SlickedBack,
            Word::Mullet => Style::Crew,
            Word::Bowl => Style::Pixie,
            Word::Shag | Word::WolfCut => Style::ShoulderLength,
            Word::ALine => Style::Bob,
            Word::Feathered | Word::Layers if female => Style::ShoulderLength,
            Word::Ringlets => Style::Curly,
            _ => return None,
        };
        Some((s, h.phrase))
    })
}

/// Curliness a curl-type word names (the last one).
pub(crate) fn implied_curl(hits: &[Hit<Word>]) -> Option<(Curliness, &'static str)> {
    hits.iter().rev().find_map(|h| match h.value {
        Word::CurlType(c, _, _) => Some((c, h.phrase)),
        Word::Ringlets => Some((Curliness::Curly, h.phrase)),
        _ => None,
    })
}

/// Length class a cut word asks for when the prompt gives none.
pub(crate) fn implied_length(hits: &[Hit<Word>]) -> Option<LengthClass> {
    hits.iter().rev().find_map(|h| match h.value {
        Word::Bowl => Some(LengthClass::Short),
        Word::Shag | Word::WolfCut => Some(LengthClass::Shoulder),
        _ => None,
    })
}

fn cut_mut(g: &mut Groom) -> &mut Cut {
    if !g.ops.iter().any(|o| matches!(o, Operator::Cut(_))) {
        g.ops.insert(0, Operator::Cut(Cut::default()));
    }
    match g.op_mut("cut") {
        Some(Operator::Cut(c)) => c,
        _ => unreachable!("inserted above"),
    }
}

fn curl_mut(g: &mut Groom) -> &mut Curl {
    if !g.ops.iter().any(|o| matches!(o, Operator::Curl(_))) {
        g.ops.push(Operator::Curl(Curl::default()));
    }
    match g.op_mut("curl") {
        Some(Operator::Curl(c)) => c,
        _ => unreachable!("pushed above"),
    }
}

fn clump_mut(g: &mut Groom) -> &mut Clump {
    if !g.ops.iter().any(|o| matches!(o, Operator::Clump(_))) {
        let at = g.ops.iter().position(|o| matches!(o, Operator::Curl(_))).unwrap_or(g.ops.len());
        g.ops.insert(at, Operator::Clump(Clump::default()));
    }
    match g.op_mut("clump") {
        Some(Operator::Clump(c)) => c,
        _ => unreachable!("inserted above"),
    }
}

/// Sets the fringe operator (replacing an earlier one), after the cut.
pub fn set_fringe(g: &mut Groom, fringe: Option<Fringe>) {
    g.ops.retain(|o| !matches!(o, Operator::Fringe(_)));
    if let Some(f) = fringe {
        let at = g.ops.iter().position(|o| matches!(o, Operator::Cut(_))).map_or(0, |k| k + 1);
        g.ops.insert(at, Operator::Fringe(f));
    }
}

/// Edits `spec.groom` (the preset of its style if it has none yet) by the style words.
pub(crate) fn apply(toks: &Tokens, spec: &mut HairSpec, hits: &[Hit<Word>], decisions: &mut Vec<Decision>) {
    if hits.is_empty() {
        return;
    }
    let mut g = groom_of(spec);
    let mut last_field: Option<&str> = None;
    for h in hits {
        let words = words_of(toks, &h.range);
        let (field, value, rule) = apply_word(&mut g, spec, h.value);
        let rule = match last_field {
            Some(prev) if field == "hair.groom.cut.field" && prev == field => format!("{rule}; last mention wins"),
            _ => rule.to_string(),
        };
        if field == "hair.groom.cut.field" {
            last_field = Some(field);
        }
        decide(decisions, words, field, value, &rule);
    }
    spec.groom = Some(g);
}

/// One word's edit: (field, value, rule) for the decision.
fn apply_word(g: &mut Groom, spec: &mut HairSpec, w: Word) -> (&'static str, String, &'static str) {
    let len = g.length_m;
    match w {
        Word::Fade { lo, hi, bottom } => {
            cut_mut(g).field = LengthField::Fade { bottom_m: bottom, band_lo: lo, band_hi: hi };
            (
                "hair.groom.cut.field",
                format!("fade {:.1} mm → full over {lo:.2}..{hi:.2} r", bottom * 1e3),
                "a fade grades the sides and back from a short guard to the top length",
            )
        }
        Word::Taper => {
            cut_mut(g).field = LengthField::Fade { bottom_m: 0.003, band_lo: -0.3, band_hi: 0.1 };
            ("hair.groom.cut.field", "taper 3 mm at the neckline".into(), "a taper grades only sideburns and neckline")
        }
        Word::Undercut => {
            cut_mut(g).field = LengthField::Undercut { side_m: 0.003, above_ear: 0.6 };
            g.length_m = len.max(0.08);
            ("hair.groom.cut.field", "undercut 3 mm below 0.6 r".into(), "an undercut is a step: short sides, long top")
        }
        Word::Mullet => {
            g.layout.zones.nape.length = 3.0;
            g.layout.zones.sides.length = 0.8;
            g.layout.side_length = 1.0;
            (
                "hair.groom.zones.nape.length",
                "3 × the front".into(),
                "a mullet: short front and sides, the nape 2–5× longer",
            )
        }
        Word::Bowl => {
            g.layout.side_length = 1.0;
            g.layout.flow = Flow::Forward;
            g.layout.zones.fringe.flow = Some(Flow::Forward);
            set_fringe(g, Some(Fringe { kind: FringeKind::Blunt, above_eyes_m: 0.02, density: 1.0 }));
            spec.fringe = true;
            (
                "hair.groom.layout",
                "one length, forward, blunt fringe".into(),
                "a bowl cut: one length all round, a fringe at the brows",
            )
        }
        Word::Caesar | Word::FrenchCrop => {
            g.layout.flow = Flow::Forward;
            g.layout.lift = 0.3;
            if w == Word::FrenchCrop {
                cut_mut(g).field = LengthField::Fade { bottom_m: 0.0015, band_lo: 0.0, band_hi: 0.5 };
            }
            ("hair.groom.layout.flow", "forward".into(), "short hair brushed forward to a short straight fringe")
        }
        Word::Quiff | Word::Pompadour => {
            let pomp = w == Word::Pompadour;
            g.layout.flow = Flow::Back;
            g.layout.zones.fringe.lift = if pomp { 3.0 } else { 2.4 };
            g.layout.zones.fringe.volume = if pomp { 2.5 } else { 1.8 };
            g.layout.zones.fringe.length = if pomp { 1.6 } else { 1.4 };
            g.layout.zones.sides.length = 0.6;
            g.length_m = len.max(0.07);
            ("hair.groom.zones.fringe", "lifted up and back".into(), "front hair swept up and back, sides short")
        }
        Word::HighTop => {
            g.layout.flow = Flow::Up;
            g.layout.gravity = 0.0;
            g.layout.lift = 1.2;
            g.layout.zones.top.length = 1.5;
            cut_mut(g).field = LengthField::Fade { bottom_m: 0.0015, band_lo: 0.0, band_hi: 0.6 };
            (
                "hair.groom.layout",
                "top standing up, sides faded".into(),
                "a high-top: faded sides, a tall flat-topped block",
            )
        }
        Word::CombOver => {
            g.layout.flow = Flow::Side;
            if g.layout.parting == crate::hair_words::Parting::None {
                g.layout.parting = crate::hair_words::Parting::Left;
            }
            ("hair.groom.layout.flow", "side".into(), "a side part with the top combed across")
        }
        Word::Shag | Word::WolfCut => {
            let wolf = w == Word::WolfCut;
            let c = cut_mut(g);
            c.layers = if wolf { 0.6 } else { 0.5 };
            c.point_cut = 0.15;
            g.layout.zones.crown.volume = 1.6;
            g.layout.noise *= 1.6;
            if wolf {
                g.layout.zones.nape.length = 1.4;
            }
            if g.fringe().is_none() {
                set_fringe(g, Some(Fringe { kind: FringeKind::Curtain, above_eyes_m: 0.015, density: 0.8 }));
                spec.fringe = true;
            }
            (
                "hair.groom.cut.layers",
                format!("{:.1}", if wolf { 0.6 } else { 0.5 }),
                "a shag: heavy layers at crown and sides with a fringe",
            )
        }
        Word::Layers | Word::Feathered => {
            let c = cut_mut(g);
            c.layers = 0.35;
            c.point_cut = c.point_cut.max(0.08);
            ("hair.groom.cut.layers", "0.35".into(), "upper hair cut shorter than the hair under it")
        }
        Word::Asymmetric => {
            cut_mut(g).asymmetry = 0.4;
            ("hair.groom.cut.asymmetry", "0.4".into(), "one side at least 30 % longer")
        }
        Word::ALine => {
            if let Hem::Plane { back_rise, .. } = &mut cut_mut(g).hem {
                *back_rise = 0.06;
            }
            ("hair.groom.cut.hem", "back raised 6 cm".into(), "an A-line: shorter at the back, longer in front")
        }
        Word::Blunt => {
            let c = cut_mut(g);
            c.point_cut = 0.0;
            if let Hem::Plane { jitter, .. } = &mut c.hem {
                *jitter = 0.002;
            }
            ("hair.groom.cut.hem", "blunt".into(), "cut straight, no feathering")
        }
        Word::Textured => {
            cut_mut(g).point_cut = 0.25;
            g.layout.noise *= 1.4;
            ("hair.groom.cut.point_cut", "0.25".into(), "textured ends: point cut, broken clumps")
        }
        Word::Fringe(kind, above) => {
            let density = if kind == FringeKind::Wispy { 0.45 } else { 1.0 };
            set_fringe(g, Some(Fringe { kind, above_eyes_m: above, density }));
            spec.fringe = true;
            (
                "hair.groom.fringe",
                format!("{kind:?} {:.0} mm above the eyes", above * 1e3).to_lowercase(),
                "named fringe",
            )
        }
        Word::CurlType(class, radius, roundness) => {
            spec.curliness = class;
            spec.c_target = class.c_target();
            g.c_target = spec.c_target;
            let c = curl_mut(g);
            c.radius_m = radius;
            c.roundness = roundness;
            if class >= Curliness::Curly {
                c.phase = CurlPhase::PerClump;
            }
            (
                "hair.groom.curl",
                format!("{} r {:.1} mm", class.name(), radius * 1e3),
                "curl type from waves to 4C coils",
            )
        }
        Word::Ringlets => {
            if spec.curliness < Curliness::Curly {
                spec.curliness = Curliness::Curly;
                spec.c_target = Curliness::Curly.c_target();
                g.c_target = spec.c_target;
            }
            let c = curl_mut(g);
            c.phase = CurlPhase::PerClump;
            c.roundness = 1.0;
            let k = clump_mut(g);
            k.tightness = k.tightness.max(0.6);
            ("hair.groom.curl.phase", "per clump".into(), "ringlets: each clump one helix, its own phase")
        }
        Word::Receding => {
            g.layout.hairline.recession_m = 0.012;
            g.layout.hairline.temple_recession_m = 0.02;
            ("hair.groom.hairline", "receded 12 mm, temples 32 mm".into(), "receding: the temples move back (an M)")
        }
        Word::WidowsPeak => {
            g.layout.hairline.widows_peak_m = 0.012;
            if g.layout.hairline.recession_m < 0.008 {
                g.layout.hairline.recession_m = 0.008;
                g.layout.hairline.temple_recession_m = g.layout.hairline.temple_recession_m.max(0.008);
            }
            ("hair.groom.hairline.widows_peak", "12 mm".into(), "a V at the centre of the front hairline")
        }
        Word::ThinningCrown => {
            g.layout.hairline.crown_thinning = 0.75;
            g.layout.hairline.crown_radius_m = 0.04;
            ("hair.groom.hairline.crown_thinning", "0.75 over 4 cm".into(), "lower density in a disc at the crown")
        }
        Word::Horseshoe => {
            g.layout.hairline.horseshoe = 1.0;
            ("hair.groom.hairline.horseshoe", "1".into(), "bald on top, hair on the sides and back")
        }
        Word::Guard(m) => {
            cut_mut(g).field = LengthField::Clipper { guard_m: m };
            ("hair.groom.cut.field", format!("clipper {:.0} mm", m * 1e3), "clipper guard length")
        }
    }
}

/// A named style of the library: a preset of the groom model, either one of the base
/// styles or a composition the words build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NamedStyle {
    Base(Style),
    /// Built from this description by the prompt parser.
    Words(&'static str, &'static str),
}

impl NamedStyle {
    pub fn name(&self) -> &'static str {
        match self {
            NamedStyle::Base(s) => s.name(),
            NamedStyle::Words(name, _) => name,
        }
    }

    /// The hair spec (with its composition) this style grows.
    pub fn spec(&self) -> HairSpec {
        match self {
            NamedStyle::Base(s) => HairSpec::for_style(*s),
            NamedStyle::Words(_, words) => crate::parse_prompt(words).expect("library descriptions are short").hair,
        }
    }
}

/// Every named style: the 17 base styles, then compositions of cuts, fringes, curl types
/// and hairlines.
pub const NAMED_STYLES: &[NamedStyle] = &[
    NamedStyle::Base(Style::BuzzCut),
    NamedStyle::Base(Style::Crew),
    NamedStyle::Base(Style::Spiky),
    NamedStyle::Base(Style::Mohawk),
    NamedStyle::Base(Style::SlickedBack),
    NamedStyle::Base(Style::SideSwept),
    NamedStyle::Base(Style::Tousled),
    NamedStyle::Base(Style::Pixie),
    NamedStyle::Base(Style::Bob),
    NamedStyle::Base(Style::ShoulderLength),
    NamedStyle::Base(Style::LongStraight),
    NamedStyle::Base(Style::LongWavy),
    NamedStyle::Base(Style::Curly),
    NamedStyle::Base(Style::TightCurls),
    NamedStyle::Base(Style::Afro),
    NamedStyle::Base(Style::Ponytail),
    NamedStyle::Base(Style::Bun),
    NamedStyle::Words("skin_fade", "a man with short hair and a skin fade"),
    NamedStyle::Words("curly_top_high_fade", "a man with short curly hair and a high fade"),
    NamedStyle::Words("undercut", "a man with slicked back hair and an undercut"),
    NamedStyle::Words("mullet", "a man with a mullet"),
    NamedStyle::Words("bowl_cut", "a boy with a bowl cut"),
    NamedStyle::Words("caesar", "a man with a caesar cut"),
    NamedStyle::Words("french_crop", "a man with a textured crop"),
    NamedStyle::Words("quiff", "a man with a quiff"),
    NamedStyle::Words("pompadour", "a man with a pompadour"),
    NamedStyle::Words("high_top", "a man with a coily high top"),
    NamedStyle::Words("comb_over", "a man with a comb over"),
    NamedStyle::Words("shag", "a woman with a shag"),
    NamedStyle::Words("wolf_cut", "a woman with a wolf cut"),
    NamedStyle::Words("long_layers", "a woman with long layered hair"),
    NamedStyle::Words("blunt_bob_bangs", "a woman with a blunt bob and blunt bangs"),
    NamedStyle::Words("a_line_bob", "a woman with an a-line bob"),
    NamedStyle::Words("asymmetric_bob", "a woman with an asymmetric bob"),
    NamedStyle::Words("long_curtain_bangs", "a woman with long straight hair and curtain bangs"),
    NamedStyle::Words("side_swept_bangs", "a woman with shoulder length hair and side swept bangs"),
    NamedStyle::Words("wispy_bangs", "a woman with long wavy hair and wispy bangs"),
    NamedStyle::Words("ringlets", "a woman with long ringlets"),
    NamedStyle::Words("beach_waves", "a woman with long beach waves"),
    NamedStyle::Words("coils_4c", "a woman with short 4c coily hair"),
    NamedStyle::Words("receding_crew", "a man with short hair and a receding hairline"),
    NamedStyle::Words("widows_peak", "a man with slicked back hair and a widow's peak"),
    NamedStyle::Words("thinning_crown", "a man with short hair and a thinning crown"),
    NamedStyle::Words("horseshoe", "a balding man with short hair"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::groom::{groom_of, LengthField, Operator};

    fn hair(p: &str) -> (HairSpec, Vec<String>) {
        let s = crate::parse_prompt(p).unwrap();
        (s.hair, s.ignored)
    }

    #[test]
    fn cut_words_become_length_fields_and_are_not_ignored() {
        let (h, ignored) = hair("A man with a skin fade");
        assert!(ignored.is_empty(), "{ignored:?}");
        let g = groom_of(&h);
        let cut = g.ops.iter().find_map(|o| if let Operator::Cut(c) = o { Some(*c) } else { None }).unwrap();
        assert!(matches!(cut.field, LengthField::Fade { bottom_m, .. } if bottom_m < 0.001), "{cut:?}");
        let (h, ignored) = hair("A woman with a wolf cut");
        assert!(ignored.is_empty(), "{ignored:?}");
        assert_eq!(h.length, LengthClass::Shoulder);
        assert!(groom_of(&h).fringe().is_some());
    }

    #[test]
    fn combinations_compose() {
        let (h, ignored) = hair("short curly hair with a high fade and curtain bangs");
        assert!(ignored.is_empty(), "{ignored:?}");
        let g = groom_of(&h);
        assert_eq!(g.fringe().unwrap().kind, FringeKind::Curtain);
        assert_eq!(h.curliness, Curliness::Curly);
        assert!(g.ops.iter().any(|o| matches!(o, Operator::Cut(c) if matches!(c.field, LengthField::Fade { .. }))));
    }

    #[test]
    fn hairline_words_move_the_hairline() {
        let (h, _) = hair("a man with a receding hairline");
        assert!(groom_of(&h).layout.hairline.temple_recession_m > 0.0);
        let (h, _) = hair("a man with a widow's peak");
        assert!(groom_of(&h).layout.hairline.widows_peak_m > 0.0);
        let (h, ignored) = hair("a man who is balding");
        assert!(!h.is_bald() && groom_of(&h).layout.hairline.horseshoe > 0.0, "{ignored:?}");
    }

    #[test]
    fn bald_wins_and_says_what_it_overrode() {
        let s = crate::parse_prompt("a bald man with a ponytail and a fade").unwrap();
        assert!(s.hair.is_bald());
        assert!(s.ignored.is_empty(), "{:?}", s.ignored);
        let over: Vec<&str> =
            s.decisions.iter().filter(|d| d.value == "(not used)").map(|d| d.words.as_str()).collect();
        assert_eq!(over, vec!["ponytail", "fade"]);
    }

    #[test]
    fn there_are_at_least_35_named_styles_with_distinct_names() {
        assert!(NAMED_STYLES.len() >= 35);
        let mut names: Vec<&str> = NAMED_STYLES.iter().map(|s| s.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), NAMED_STYLES.len());
        for s in NAMED_STYLES {
            if let NamedStyle::Words(name, words) = s {
                let p = crate::parse_prompt(words).unwrap();
                assert!(p.ignored.is_empty(), "{name}: {:?}", p.ignored);
                assert!(p.hair.groom.is_some(), "{name}: the words built no composition");
            }
        }
    }
}
