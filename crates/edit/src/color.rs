//! Colours for `--recolor`: the spec crate's colour words, or `#RRGGBB` mapped onto the
//! melanin parametrisation.

use crate::EditError;
use strandhead_spec::hair_words::{color_by_name, color_names, srgb_to_linear, HairColor};

/// A colour word ("platinum blonde", "jet-black") or `#RRGGBB`.
pub fn parse_color(s: &str) -> Result<HairColor, EditError> {
    let t = s.trim();
    if t.starts_with('#') {
        return color_from_hex(t);
    }
    color_by_name(t).ok_or_else(|| EditError::BadColor(s.to_string()))
}

/// `#RRGGBB` as a hair colour: melanin and redness from the closest natural colour word (in
/// linear RGB); when no natural colour is close (a dyed shade) the hex colour becomes the
/// dye tint over that melanin.
pub fn color_from_hex(s: &str) -> Result<HairColor, EditError> {
    let h = s.trim().trim_start_matches('#');
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(EditError::BadColor(s.to_string()));
    }
    let byte = |k: usize| u8::from_str_radix(&h[k..k + 2], 16).map(|b| b as f32 / 255.0);
    let srgb = [byte(0), byte(2), byte(4)];
    let srgb = [
        srgb[0].clone().map_err(|_| EditError::BadColor(s.to_string()))?,
        srgb[1].clone().map_err(|_| EditError::BadColor(s.to_string()))?,
        srgb[2].clone().map_err(|_| EditError::BadColor(s.to_string()))?,
    ];
    let lin = srgb.map(srgb_to_linear);
    let (best, dist) = color_names()
        .filter_map(color_by_name)
        .filter(|c| c.tint_srgb.is_none())
        .map(|c| {
            let l = c.linear_rgb();
            let d = (0..3).map(|k| (l[k] - lin[k]).powi(2)).sum::<f32>().sqrt();
            (c, d)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| EditError::BadColor(s.to_string()))?;
    Ok(HairColor {
        name: format!("#{}", h.to_ascii_lowercase()),
        srgb,
        melanin: best.melanin,
        melanin_redness: best.melanin_redness,
        tint_srgb: if dist > 0.08 { Some(srgb) } else { None },
    })
}
