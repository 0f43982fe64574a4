//! MakeHuman's macro-target blending rules and the detail modifiers, as weights on
//! target files.
//!
//! Macro variables (all 0..1 as in `targets/macrodetails/macro.json`) are split into the
//! weights of their named anchors the way MakeHuman does it:
//! - gender g: female 1 − g, male g;
//! - age a: below 0.5, baby = max(0, 1 − a/0.1875), young = max(0, (a − 0.1875)/0.3125),
//!   child = max(0, min(1, a/0.1875) − young); from 0.5, old = 2a − 1, young = 1 − old;
//! - muscle, weight: min = max(0, 1 − 2v), max = max(0, 2v − 1), average = 1 − min − max;
//! - proportions: uncommon = max(0, 1 − 2p), ideal = max(0, 2p − 1) (regular has no file);
//! - height: min = max(0, 1 − 2h), max = max(0, 2h − 1);
//! - ethnicity: african, asian, caucasian normalised to sum to 1.
//!
//! Each macro file's weight is the product of its anchors' weights, following the
//! combinations listed in `macro.json`: `race-gender-age`, `universal-gender-age-muscle-
//! weight`, `proportions/gender-age-muscle-weight-proportion` and
//! `height/gender-age-muscle-weight-height`. Files that MakeHuman does not ship (there are
//! no baby proportion targets) contribute nothing, as in MakeHuman.

use crate::mhdata::Modifier;
use crate::HeadError;
use std::collections::BTreeMap;
use strandhead_spec::head_words::HeadSpec;

/// Weights below this are dropped (they move no vertex by a visible amount).
const MIN_WEIGHT: f32 = 1e-4;

/// Anchor weights of one macro variable, in `macro.json` order.
pub fn anchors(var: &str, v: f32) -> Vec<(&'static str, f32)> {
    let v = v.clamp(0.0, 1.0);
    let lo = (1.0 - 2.0 * v).max(0.0);
    let hi = (2.0 * v - 1.0).max(0.0);
    match var {
        "gender" => vec![("female", 1.0 - v), ("male", v)],
        "age" => {
            let (baby, child, young, old) = if v < 0.5 {
                let young = ((v - 0.1875) / 0.3125).max(0.0);
                let child = ((v / 0.1875).min(1.0) - young).max(0.0);
                ((1.0 - v / 0.1875).max(0.0), child, young, 0.0)
            } else {
                let old = 2.0 * v - 1.0;
                (0.0, 0.0, 1.0 - old, old)
            };
            vec![("baby", baby), ("child", child), ("young", young), ("old", old)]
        }
        "muscle" => vec![("minmuscle", lo), ("averagemuscle", 1.0 - lo - hi), ("maxmuscle", hi)],
        "weight" => vec![("minweight", lo), ("averageweight", 1.0 - lo - hi), ("maxweight", hi)],
        "proportions" => vec![("uncommonproportions", lo), ("idealproportions", hi)],
        "height" => vec![("minheight", lo), ("maxheight", hi)],
        _ => Vec::new(),
    }
}

/// Checks a spec's ranges; names the field that is wrong.
pub fn validate(spec: &HeadSpec) -> Result<(), HeadError> {
    let unit = [
        ("gender", spec.gender),
        ("weight", spec.weight),
        ("muscle", spec.muscle),
        ("proportions", spec.proportions),
        ("height", spec.height),
    ];
    for (name, v) in unit {
        if !(0.0..=1.0).contains(&v) {
            return Err(HeadError::Spec(format!("{name} = {v}: must be in 0..1")));
        }
    }
    if !(1.0..=90.0).contains(&spec.age_years) {
        return Err(HeadError::Spec(format!("age_years = {}: must be in 1..90 (MakeHuman's range)", spec.age_years)));
    }
    let eth = [("african", spec.african), ("asian", spec.asian), ("caucasian", spec.caucasian)];
    for (name, v) in eth {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(HeadError::Spec(format!("{name} = {v}: ethnicity weights must be finite and >= 0")));
        }
    }
    if spec.african + spec.asian + spec.caucasian <= 0.0 {
        return Err(HeadError::Spec("african + asian + caucasian is 0: give at least one a positive weight".into()));
    }
    if !(-1.0..=1.0).contains(&spec.skin_tone) {
        return Err(HeadError::Spec(format!("skin_tone = {}: must be in -1..1", spec.skin_tone)));
    }
    if let Some(c) = spec.skin_srgb {
        if c.iter().any(|x| !(0.0..=1.0).contains(x)) {
            return Err(HeadError::Spec(format!("skin_srgb = {c:?}: channels must be in 0..1")));
        }
    }
    Ok(())
}

/// Target files (relative to `targets/`, without `.target.gz`) and their weights for a
/// spec, sorted by name so that the blend order, and so the mesh, is deterministic.
pub fn target_weights(spec: &HeadSpec, catalog: &BTreeMap<String, Modifier>) -> Result<Vec<(String, f32)>, HeadError> {
    validate(spec)?;
    let mut out: BTreeMap<String, f32> = BTreeMap::new();
    let mut add = |name: String, w: f32| {
        if w.abs() > MIN_WEIGHT {
            *out.entry(name).or_default() += w;
        }
    };
    let sum = spec.african + spec.asian + spec.caucasian;
    let races = [("african", spec.african / sum), ("asian", spec.asian / sum), ("caucasian", spec.caucasian / sum)];
    let genders = anchors("gender", spec.gender);
    let ages = anchors("age", spec.age_macro());
    let muscles = anchors("muscle", spec.muscle);
    let weights = anchors("weight", spec.weight);
    let props = anchors("proportions", spec.proportions);
    let heights = anchors("height", spec.height);
    for (r, rw) in races {
        for &(g, gw) in &genders {
            for &(a, aw) in &ages {
                add(format!("macrodetails/{r}-{g}-{a}"), rw * gw * aw);
            }
        }
    }
    for &(g, gw) in &genders {
        for &(a, aw) in &ages {
            for &(m, mw) in &muscles {
                for &(w, ww) in &weights {
                    let base = gw * aw * mw * ww;
                    add(format!("macrodetails/universal-{g}-{a}-{m}-{w}"), base);
                    if a != "baby" {
                        for &(p, pw) in &props {
                            add(format!("macrodetails/proportions/{g}-{a}-{m}-{w}-{p}"), base * pw);
                        }
                    }
                    for &(h, hw) in &heights {
                        add(format!("macrodetails/height/{g}-{a}-{m}-{w}-{h}"), base * hw);
                    }
                }
            }
        }
    }
    for (key, &v) in &spec.targets {
        let m = catalog.get(key).ok_or_else(|| {
            let group = key.split('/').next().unwrap_or("");
            let near: Vec<&str> =
                catalog.keys().filter(|k| k.starts_with(&format!("{group}/"))).map(String::as_str).take(8).collect();
            HeadError::Spec(format!("unknown modifier `{key}` (some in that group: {})", near.join(", ")))
        })?;
        if !v.is_finite() || v.abs() > 1.0 {
            return Err(HeadError::Spec(format!("modifier {key} = {v}: must be in -1..1")));
        }
        if v < 0.0 && m.negative.is_empty() {
            return Err(HeadError::Spec(format!("modifier {key} = {v}: this modifier is one-sided, use 0..1")));
        }
        let names = if v < 0.0 { &m.negative } else { &m.positive };
        for n in names {
            add(n.clone(), v.abs());
        }
    }
    Ok(out.into_iter().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(a: &[(&str, f32)]) -> f32 {
        a.iter().map(|x| x.1).sum()
    }

    #[test]
    fn anchors_partition_unity_and_hit_the_named_points() {
        for i in 0..=100 {
            let v = i as f32 / 100.0;
            for var in ["gender", "age", "muscle", "weight"] {
                let a = anchors(var, v);
                assert!((sum(&a) - 1.0).abs() < 1e-5, "{var} {v}: {a:?}");
                assert!(a.iter().all(|x| x.1 >= 0.0));
            }
        }
        let at = |v: f32, name: &str| anchors("age", v).into_iter().find(|x| x.0 == name).unwrap().1;
        assert_eq!(at(0.0, "baby"), 1.0);
        assert!((at(0.1875, "child") - 1.0).abs() < 1e-6);
        assert!((at(0.5, "young") - 1.0).abs() < 1e-6);
        assert_eq!(at(1.0, "old"), 1.0);
        assert!(at(0.3, "child") > 0.0 && at(0.3, "young") > 0.0 && at(0.3, "baby") == 0.0);
        assert_eq!(anchors("weight", 0.5), vec![("minweight", 0.0), ("averageweight", 1.0), ("maxweight", 0.0)]);
    }

    #[test]
    fn default_spec_weights_follow_the_rules() {
        let w = target_weights(&HeadSpec::default(), &BTreeMap::new()).unwrap();
        let get = |n: &str| w.iter().find(|x| x.0 == n).map(|x| x.1);
        // 25 years, gender 0.5, equal ethnicities: each race-gender-young file at 1/6.
        assert!((get("macrodetails/caucasian-male-young").unwrap() - 1.0 / 6.0).abs() < 1e-6);
        assert!(get("macrodetails/caucasian-male-old").is_none());
        assert!((get("macrodetails/universal-female-young-averagemuscle-averageweight").unwrap() - 0.5).abs() < 1e-6);
        // Proportions and height at 0.5 add nothing.
        assert!(w.iter().all(|x| !x.0.contains("proportions/") && !x.0.contains("height/")));
        let race_sum: f32 = w.iter().filter(|x| !x.0.contains("universal")).map(|x| x.1).sum();
        assert!((race_sum - 1.0).abs() < 1e-5);
    }

    #[test]
    fn bad_specs_name_the_field() {
        let s = HeadSpec { gender: 1.5, ..Default::default() };
        assert!(target_weights(&s, &BTreeMap::new()).unwrap_err().to_string().contains("gender"));
        let s = HeadSpec { african: 0.0, asian: 0.0, caucasian: 0.0, ..Default::default() };
        assert!(target_weights(&s, &BTreeMap::new()).unwrap_err().to_string().contains("african"));
        let mut s = HeadSpec::default();
        s.targets.insert("ears/nonsense".into(), 0.5);
        assert!(target_weights(&s, &BTreeMap::new()).unwrap_err().to_string().contains("ears/nonsense"));
    }
}
