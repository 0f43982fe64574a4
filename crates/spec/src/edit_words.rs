//! Edit by words: "shorter, in a high ponytail, dyed copper" applied to an existing
//! [`Spec`]. The head is left as it was; the hair keeps everything the words leave alone.
//!
//! # Rules
//!
//! 1. **Relative words** change the existing value: "shorter" / "longer" (± one step of
//!    30 % of the length, crossing into the next length class where it must; "much" doubles
//!    the step), "curlier" / "straighter" (one curliness class), "more volume" / "flatter".
//! 2. **Absolute words** are read as in a prompt ([`crate::parse_prompt`]); a field changes
//!    only where the words named it (a decision whose words are not `(default)`). A new
//!    style word starts from that style's preset; otherwise the existing composition is kept
//!    and the style words edit it ("with curtain bangs" adds a fringe to the same cut).
//! 3. "no bangs" / "no fringe" removes the fringe operator.
//! 4. Every change is appended to `decisions` with the rule `edit: …`; the original prompt
//!    gains the edit words after a `|`.

use crate::groom::groom_of;
use crate::hair_words::{Curliness, LengthClass, Style};
use crate::{parse_prompt, Decision, Spec, SpecError, Tokens};

const CLASSES: [LengthClass; 5] =
    [LengthClass::Buzz, LengthClass::Short, LengthClass::Chin, LengthClass::Shoulder, LengthClass::Long];
const CURLS: [Curliness; 5] =
    [Curliness::Straight, Curliness::Normal, Curliness::Wavy, Curliness::Curly, Curliness::CoilyAfro];

fn record(d: &mut Vec<Decision>, words: &str, field: &str, value: String, rule: &str) {
    d.push(Decision { words: words.into(), field: field.into(), value, rule: format!("edit: {rule}") });
}

/// `old` with its hair changed by `words`.
pub fn edit_spec(old: &Spec, words: &str) -> Result<Spec, SpecError> {
    let mut toks = Tokens::new(words);
    let mut out = old.clone();
    out.prompt = format!("{} | {}", old.prompt, words);
    let mut d = Vec::new();

    // Rule 1: relative words, consumed before the prompt parser sees the rest.
    let mut length_steps = 0i32;
    for (phrase, steps) in [("much shorter", -2), ("much longer", 2), ("shorter", -1), ("longer", 1)] {
        while toks.take(phrase).is_some() {
            length_steps += steps;
        }
    }
    let mut curl_steps = 0i32;
    for (phrase, steps) in [("curlier", 1), ("more curly", 1), ("straighter", -1), ("less curly", -1)] {
        while toks.take(phrase).is_some() {
            curl_steps += steps;
        }
    }
    let mut volume = 1.0f32;
    for (phrase, f) in [("more volume", 1.4f32), ("less volume", 0.7), ("flatter", 0.7), ("bigger", 1.4)] {
        while toks.take(phrase).is_some() {
            volume *= f;
        }
    }
    let rest: Vec<String> = toks.words.iter().filter(|t| !t.used).map(|t| t.text.clone()).collect();
    let rest = rest.join(" ");
    let parsed = parse_prompt(&rest)?;
    let named = |field: &str| parsed.decisions.iter().any(|x| x.field == field && x.words != "(default)");
    let groom_words = parsed.decisions.iter().any(|x| x.field.starts_with("hair.groom") && x.words != "(default)");
    let h = &mut out.hair;
    let new = &parsed.hair;

    // Rule 2: absolute words.
    let style_changed = named("hair.style") && new.style != h.style;
    if style_changed {
        record(&mut d, words, "hair.style", new.style.name().into(), "a new style word starts from its preset");
        h.style = new.style;
        h.groom = None;
        if !named("hair.length") {
            // The old length where the new cut allows it.
            let (lo, hi) = new.style.length_range();
            let c = h.length.clamp(lo, hi);
            if c != h.length {
                h.length = c;
                h.length_m = c.typical_m();
            }
        }
    }
    if named("hair.length") {
        h.length = new.length;
        h.length_m = new.length_m;
        record(&mut d, words, "hair.length", new.length.name().into(), "named length");
    }
    if named("hair.curliness") || (style_changed && new.style.forces_curliness()) {
        h.curliness = new.curliness;
        h.c_target = new.c_target;
        record(&mut d, words, "hair.curliness", new.curliness.name().into(), "named curl");
    }
    if named("hair.color") {
        h.color = new.color.clone();
        record(&mut d, words, "hair.color", new.color.name.clone(), "named colour");
    }
    if named("hair.parting") {
        h.parting = new.parting;
    }
    if named("hair.volume") {
        h.volume = new.volume;
    }
    if named("hair.frizz") {
        h.frizz = new.frizz;
    }
    if named("hair.fringe") || (groom_words && new.fringe) {
        h.fringe = new.fringe;
        record(&mut d, words, "hair.fringe", new.fringe.to_string(), "named fringe");
    }

    // Relative words.
    if length_steps != 0 && !h.is_bald() {
        let mut m = h.length_m * 1.3f32.powi(length_steps);
        let (lo, hi) = h.style.length_range();
        let mut class = h.length;
        while m < class.range_m().0 && class > lo {
            class = CLASSES[CLASSES.iter().position(|&c| c == class).unwrap_or(1).saturating_sub(1)];
        }
        while m > class.range_m().1 && class < hi {
            class = CLASSES[(CLASSES.iter().position(|&c| c == class).unwrap_or(1) + 1).min(4)];
        }
        let (rlo, rhi) = class.range_m();
        m = m.clamp(rlo, rhi);
        record(
            &mut d,
            if length_steps < 0 { "shorter" } else { "longer" },
            "hair.length_m",
            format!("{m:.3} ({})", class.name()),
            "30 % per step, within the cut's length range",
        );
        h.length = class;
        h.length_m = m;
    }
    if curl_steps != 0 && !h.style.forces_curliness() && !h.is_bald() {
        let k = CURLS.iter().position(|&c| c == h.curliness).unwrap_or(1) as i32;
        let c = CURLS[(k + curl_steps).clamp(0, 3) as usize];
        h.curliness = c;
        h.c_target = c.c_target();
        record(&mut d, "curlier/straighter", "hair.curliness", c.name().into(), "one curl class per step");
    }
    if volume != 1.0 {
        h.volume = (h.volume * volume).clamp(0.3, 3.0);
        record(&mut d, "volume", "hair.volume", format!("{:.2}", h.volume), "relative volume");
    }

    // The composition: the preset of the (possibly new) style with its length and curl,
    // or the old composition; then the edit's style words.
    let mut g = if style_changed || h.groom.is_none() {
        let mut base = h.clone();
        base.groom = None;
        crate::groom::Groom::preset(&base)
    } else {
        groom_of(h)
    };
    if !style_changed {
        if let Some(old_g) = &old.hair.groom {
            // Keep what earlier words built (layout edits, operators), with the new length
            // and curl.
            g = old_g.clone();
        }
    }
    g.length_m = h.length_m;
    g.c_target = h.c_target;
    if let Some(pg) = &new.groom {
        // The edit's style words, applied to this composition: replay its decisions.
        merge_groom_edits(&mut g, pg, &parsed);
    }
    if named("hair.fringe") && !new.fringe {
        crate::style_words::set_fringe(&mut g, None);
    } else if named("hair.fringe") && new.fringe && g.fringe().is_none() {
        crate::style_words::set_fringe(&mut g, Some(crate::groom::Fringe::default()));
    }
    h.groom = Some(g);
    if h.style == Style::Bald {
        h.groom = None;
    }
    out.decisions.extend(d);
    out.ignored.extend(parsed.ignored);
    Ok(out)
}

/// Carries the parts of `edited` (the composition the edit words built on their own) that
/// those words set into `g`: the cut, fringe and curl operators and the hairline / zones.
fn merge_groom_edits(g: &mut crate::groom::Groom, edited: &crate::groom::Groom, parsed: &Spec) {
    use crate::groom::Operator;
    let set = |prefix: &str| parsed.decisions.iter().any(|x| x.field.starts_with(prefix) && x.words != "(default)");
    if set("hair.groom.hairline") {
        g.layout.hairline = edited.layout.hairline;
    }
    if set("hair.groom.zones") || set("hair.groom.layout") {
        g.layout.zones = edited.layout.zones;
        g.layout.flow = edited.layout.flow;
    }
    for (prefix, name) in [("hair.groom.cut", "cut"), ("hair.groom.fringe", "fringe"), ("hair.groom.curl", "curl")] {
        if !set(prefix) {
            continue;
        }
        if let Some(op) = edited.ops.iter().find(|o| o.name() == name) {
            match g.ops.iter_mut().find(|o| o.name() == name) {
                Some(slot) => *slot = op.clone(),
                None => {
                    let at = match op {
                        Operator::Cut(_) => 0,
                        Operator::Fringe(_) => 1.min(g.ops.len()),
                        _ => g.ops.len(),
                    };
                    g.ops.insert(at, op.clone());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shorter_ponytail_copper_changes_only_what_it_names() {
        let old = parse_prompt("a woman with long wavy chestnut brown hair").unwrap();
        let e = edit_spec(&old, "shorter, in a high ponytail, dyed copper").unwrap();
        assert_eq!(e.head, old.head, "the head is untouched");
        assert_eq!(e.hair.style, Style::Ponytail);
        assert_eq!(e.hair.color.name, "copper");
        assert!(e.hair.length_m < old.hair.length_m);
        assert_eq!(e.hair.curliness, old.hair.curliness, "curl left alone");
        assert!(e.decisions.len() > old.decisions.len());
    }

    #[test]
    fn fringe_words_edit_the_same_cut() {
        let old = parse_prompt("a woman with a bob").unwrap();
        let e = edit_spec(&old, "with curtain bangs").unwrap();
        assert_eq!(e.hair.style, Style::Bob);
        let g = e.hair.groom.as_ref().unwrap();
        assert_eq!(g.fringe().unwrap().kind, crate::groom::FringeKind::Curtain);
        let back = edit_spec(&e, "no bangs").unwrap();
        assert!(back.hair.groom.as_ref().unwrap().fringe().is_none());
        assert!(!back.hair.fringe);
    }

    #[test]
    fn relative_words_step_the_length_and_the_curl() {
        let old = parse_prompt("a man with short hair").unwrap();
        let e = edit_spec(&old, "longer and curlier").unwrap();
        assert!((e.hair.length_m / old.hair.length_m - 1.3).abs() < 1e-3);
        assert_eq!(e.hair.curliness, Curliness::Wavy);
    }
}
