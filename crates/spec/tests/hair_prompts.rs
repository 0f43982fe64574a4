//! Table tests: the paper's 30 evaluation prompts (appendix "Prompt List") and paraphrases,
//! each with the expected style, length class, curliness class and colour.

use strandhead_spec::hair_words::{Curliness as C, LengthClass as L, Parting, Style as S};
use strandhead_spec::parse_prompt;

type Row = (&'static str, S, L, C, &'static str);

const PAPER: &[Row] = &[
    (
        "A beautiful girl with delicate features and long, silky black wavy hair.",
        S::LongWavy,
        L::Long,
        C::Wavy,
        "black",
    ),
    (
        "A cheerful fat European man with a short, spiky light brown haircut.",
        S::Spiky,
        L::Short,
        C::Normal,
        "light brown",
    ),
    ("A confident black woman with a curly dark brown afro.", S::Afro, L::Chin, C::CoilyAfro, "dark brown"),
    (
        "A handsome American man with slicked-back sandy blonde hair.",
        S::SlickedBack,
        L::Short,
        C::Straight,
        "sandy blonde",
    ),
    ("A kind grandmother with big ears and a silver curly bob hairstyle.", S::Bob, L::Chin, C::Curly, "silver"),
    ("A lively European boy with tousled light brown hair.", S::Tousled, L::Short, C::Normal, "light brown"),
    ("A lively black girl with tight, curly dark brown hair.", S::TightCurls, L::Shoulder, C::CoilyAfro, "dark brown"),
    (
        "A mature African man with deep-set eyes and a short, curly black afro.",
        S::Afro,
        L::Short,
        C::CoilyAfro,
        "black",
    ),
    (
        "A mature European woman with a straight nose and medium-length, straight auburn hair.",
        S::ShoulderLength,
        L::Shoulder,
        C::Straight,
        "auburn",
    ),
    (
        "A middle-aged Hispanic woman with a strong jawline and medium-length, wavy magenta hair.",
        S::ShoulderLength,
        L::Shoulder,
        C::Wavy,
        "magenta",
    ),
    (
        "A muscular European man with a wide forehead and slicked-back black hair.",
        S::SlickedBack,
        L::Short,
        C::Straight,
        "black",
    ),
    (
        "A serious white man with a sharp nose and a slicked-back, jet-black hairstyle.",
        S::SlickedBack,
        L::Short,
        C::Straight,
        "jet black",
    ),
    (
        "A sexy woman with full lips and long, wavy chestnut brown hair.",
        S::LongWavy,
        L::Long,
        C::Wavy,
        "chestnut brown",
    ),
    ("A strong American man with a gray beard and a curly silver haircut.", S::Curly, L::Short, C::Curly, "silver"),
    (
        "A strong man with a broad nose and a short, spiky dark brown haircut.",
        S::Spiky,
        L::Short,
        C::Normal,
        "dark brown",
    ),
    (
        "A strong man with a strong jaw and a medium-length, wavy black hairstyle.",
        S::ShoulderLength,
        L::Shoulder,
        C::Wavy,
        "black",
    ),
    (
        "A stylish African woman with a sleek, shoulder-length black bob haircut.",
        S::Bob,
        L::Shoulder,
        C::Straight,
        "black",
    ),
    (
        "A thin man with a sharp jawline and a spiky light brown mohawk hairstyle.",
        S::Mohawk,
        L::Short,
        C::Straight,
        "light brown",
    ),
    (
        "A wise elderly European grandfather with wrinkles and a side-swept silver haircut.",
        S::SideSwept,
        L::Short,
        C::Normal,
        "silver",
    ),
    ("A wise, elderly grandfather with a classic short curly white haircut.", S::Curly, L::Short, C::Curly, "white"),
    ("An elderly African grandmother with wrinkles and a curly gray afro.", S::Afro, L::Chin, C::CoilyAfro, "gray"),
    (
        "An elderly Caucasian grandmother with thin lips and a straight, short silver bob.",
        S::Bob,
        L::Chin,
        C::Straight,
        "silver",
    ),
    ("Angelina Jolie with long, wavy chestnut brown hair.", S::LongWavy, L::Long, C::Wavy, "chestnut brown"),
    ("Beyoncé with voluminous, curly honey blonde hair.", S::Curly, L::Shoulder, C::Curly, "honey blonde"),
    ("Emma Watson with a short, wavy brown bob.", S::Bob, L::Chin, C::Wavy, "brown"),
    ("Lionel Messi with a blonde mohawk hairstyle.", S::Mohawk, L::Short, C::Straight, "blonde"),
    ("Michael Jordan with a short, neatly-trimmed black buzz cut.", S::BuzzCut, L::Buzz, C::Straight, "black"),
    ("Morgan Freeman with a curly brown afro.", S::Afro, L::Chin, C::CoilyAfro, "brown"),
    ("Rihanna with a sleek, long black hairstyle.", S::LongStraight, L::Long, C::Straight, "black"),
    (
        "Taylor Swift with long, straight platinum blonde hair.",
        S::LongStraight,
        L::Long,
        C::Straight,
        "platinum blonde",
    ),
];

/// Our own paraphrases: other word orders, synonyms, hyphen/space forms, plus the styles the
/// paper's list does not use.
const PARAPHRASES: &[Row] = &[
    (
        "a woman whose hair is long and straight and platinum-blonde",
        S::LongStraight,
        L::Long,
        C::Straight,
        "platinum blonde",
    ),
    ("man, buzzcut, black", S::BuzzCut, L::Buzz, C::Straight, "black"),
    ("slicked back jet black hair on a serious man", S::SlickedBack, L::Short, C::Straight, "jet black"),
    ("a young woman with a high ponytail of auburn hair", S::Ponytail, L::Long, C::Normal, "auburn"),
    ("a ballerina with a tight bun, dark brown hair, woman", S::Bun, L::Shoulder, C::Normal, "dark brown"),
    ("pixie cut, platinum", S::Pixie, L::Short, C::Normal, "platinum"),
    ("a boy with messy sandy-blonde hair", S::Tousled, L::Short, C::Normal, "sandy blonde"),
    ("a man with a grey crew cut", S::Crew, L::Short, C::Normal, "grey"),
    ("a girl with long curly red hair", S::Curly, L::Long, C::Curly, "red"),
    ("medium length hair that is wavy and magenta", S::ShoulderLength, L::Shoulder, C::Wavy, "magenta"),
    ("a woman with chin-length straight black hair", S::Bob, L::Chin, C::Straight, "black"),
    ("an old man with a short side-swept haircut", S::SideSwept, L::Short, C::Normal, "gray"),
    ("coily hair, black", S::TightCurls, L::Short, C::CoilyAfro, "black"),
    ("a woman", S::ShoulderLength, L::Shoulder, C::Normal, "dark brown"),
    ("a man", S::Crew, L::Short, C::Normal, "dark brown"),
    ("long wavy hair", S::LongWavy, L::Long, C::Wavy, "dark brown"),
    ("a long bob, chestnut", S::Bob, L::Shoulder, C::Normal, "chestnut"),
    ("an afro that is straight", S::Afro, L::Chin, C::CoilyAfro, "dark brown"),
];

fn check(rows: &[Row]) {
    let mut failures = Vec::new();
    for &(prompt, style, length, curl, color) in rows {
        let spec = parse_prompt(prompt).unwrap();
        let h = &spec.hair;
        let got = (h.style, h.length, h.curliness, h.color.name.as_str());
        if got != (style, length, curl, color) {
            failures.push(format!(
                "{prompt:?}\n   want {:?}\n   got  {:?}\n   decisions {:#?}",
                (style, length, curl, color),
                got,
                spec.decisions
            ));
        }
        // Invariants of every spec.
        let (lo, hi) = h.length.range_m();
        assert!(h.length_m >= lo && h.length_m <= hi, "{prompt}: length {} outside {lo}..{hi}", h.length_m);
        assert_eq!(h.c_target, h.curliness.c_target(), "{prompt}");
        let (slo, shi) = h.style.length_range();
        assert!(h.length >= slo && h.length <= shi, "{prompt}: length class outside the style's range");
        assert!(spec.decisions.iter().any(|d| d.field == "hair.style"), "{prompt}: no style decision");
        assert!(spec.decisions.iter().any(|d| d.field == "hair.color"), "{prompt}: no colour decision");
        for w in ["hair", "haircut", "hairstyle"] {
            assert!(!spec.ignored.iter().any(|i| i == w), "{prompt}: hair noun {w} ignored");
        }
    }
    assert!(failures.is_empty(), "{} of {} rows failed:\n{}", failures.len(), rows.len(), failures.join("\n"));
}

#[test]
fn paper_prompts() {
    assert_eq!(PAPER.len(), 30);
    check(PAPER);
}

#[test]
fn paraphrases() {
    check(PARAPHRASES);
}

#[test]
fn last_mention_wins_and_is_recorded() {
    let s = parse_prompt("straight hair, no, curly hair").unwrap();
    assert_eq!(s.hair.curliness, C::Curly);
    let d = s.decisions.iter().find(|d| d.field == "hair.curliness").unwrap();
    assert!(d.rule.contains("last mention wins") && d.rule.contains("straight"), "{d:?}");
    let s = parse_prompt("black hair dyed blonde").unwrap();
    assert_eq!(s.hair.color.name, "blonde");
    let s = parse_prompt("short hair, actually long hair").unwrap();
    assert_eq!(s.hair.length, L::Long);
}

#[test]
fn cut_noun_beats_adjective_whatever_the_order() {
    for p in ["spiky mohawk", "mohawk, spiky"] {
        assert_eq!(parse_prompt(p).unwrap().hair.style, S::Mohawk, "{p}");
    }
}

#[test]
fn length_clamped_into_the_cut() {
    let s = parse_prompt("a long buzz cut").unwrap();
    assert_eq!(s.hair.length, L::Buzz);
    assert!(s.decisions.iter().any(|d| d.field == "hair.length" && d.rule.contains("clamped")));
}

#[test]
fn bald_means_no_hair() {
    for p in ["a bald man", "A man with a shaved head", "an old man with no hair and a gray beard"] {
        let h = parse_prompt(p).unwrap().hair;
        assert!(h.is_bald(), "{p}");
        assert_eq!(h.length_m, 0.0);
        assert_eq!(h.c_target, 0.0);
    }
}

#[test]
fn colours_map_to_melanin() {
    let get = |p: &str| parse_prompt(p).unwrap().hair.color;
    let black = get("black hair");
    let blonde = get("blonde hair");
    let white = get("white hair");
    assert!(black.melanin > blonde.melanin && blonde.melanin > white.melanin);
    assert!(get("auburn hair").melanin_redness > get("dark brown hair").melanin_redness);
    assert!(get("magenta hair").tint_srgb.is_some(), "dyed colours carry a tint");
    assert!(get("chestnut brown hair").tint_srgb.is_none());
    assert_eq!(get("gray hair").srgb, get("grey hair").srgb);
    for name in strandhead_spec::hair_words::color_names() {
        let c = strandhead_spec::hair_words::color_by_name(name).unwrap();
        assert!(c.melanin >= 0.0 && c.melanin <= 1.0 && c.melanin_redness >= 0.0 && c.melanin_redness <= 1.0);
        assert!(c.srgb.iter().all(|v| (0.0..=1.0).contains(v)));
        let lin = c.linear_rgb();
        assert!(lin.iter().zip(c.srgb).all(|(l, s)| *l <= s + 1e-6), "linear is darker than sRGB");
    }
}

#[test]
fn parting_and_fringe() {
    let h = parse_prompt("long hair with a left part and bangs").unwrap().hair;
    assert_eq!(h.parting, Parting::Left);
    assert!(h.fringe);
    let h = parse_prompt("long straight hair with a middle part").unwrap().hair;
    assert_eq!(h.parting, Parting::Centre);
    assert!(!h.fringe);
}

#[test]
fn unused_words_are_ignored_hair_words_are_not() {
    let s = parse_prompt("long wavy chestnut brown hair with sparkly glitter").unwrap();
    assert!(s.ignored.contains(&"sparkly".to_string()) && s.ignored.contains(&"glitter".to_string()));
    for w in ["long", "wavy", "chestnut", "brown", "hair"] {
        assert!(!s.ignored.contains(&w.to_string()), "{w}");
    }
}

#[test]
fn spec_round_trips_through_json() {
    let s = parse_prompt("Beyoncé with voluminous, curly honey blonde hair.").unwrap();
    let j = serde_json::to_string(&s).unwrap();
    let back: strandhead_spec::Spec = serde_json::from_str(&j).unwrap();
    assert_eq!(back, s);
    assert!(j.contains("\"style\":\"curly\""));
    assert!(s.hair.volume > 1.0);
}
