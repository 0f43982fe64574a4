//! The braid / twist / loc / tie operator of the groom stack as data, and the words that
//! name its styles. Each [`BraidStyle`] is a preset of the hair crate's braiding operator
//! (`strandhead_hair::braid_styles::preset`, which owns the geometry: braid radii, tie
//! points, parting grids); [`BRAID_WORDS`] is the table the hair parser matches (longest
//! phrase first). Length, curl, colour and fringe words combine with these as with any
//! style ("long box braids" are long braids; "coily hair in two afro puffs" makes large
//! puffs, since curlier hair makes a larger puff).

use serde::{Deserialize, Serialize};

/// The braided, twisted, locked and tied styles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BraidStyle {
    OnePlait,
    TwoPlaits,
    BraidedPonytail,
    Fishtail,
    FrenchBraid,
    DutchBraid,
    TwoFrenchBraids,
    TwoDutchBraids,
    BoxBraids,
    MicroBraids,
    Cornrows,
    CurvedCornrows,
    ZigzagCornrows,
    Twists,
    Locs,
    Microlocs,
    HighPonytail,
    LowPonytail,
    SidePonytail,
    Pigtails,
    Bun,
    Chignon,
    TopKnot,
    ManBun,
    SpaceBuns,
    AfroPuff,
    AfroPuffs,
    HalfUp,
}

impl BraidStyle {
    /// Every style, in the order the contact sheet shows them.
    pub const ALL: [BraidStyle; 28] = [
        BraidStyle::OnePlait,
        BraidStyle::TwoPlaits,
        BraidStyle::BraidedPonytail,
        BraidStyle::Fishtail,
        BraidStyle::FrenchBraid,
        BraidStyle::DutchBraid,
        BraidStyle::TwoFrenchBraids,
        BraidStyle::TwoDutchBraids,
        BraidStyle::BoxBraids,
        BraidStyle::MicroBraids,
        BraidStyle::Cornrows,
        BraidStyle::CurvedCornrows,
        BraidStyle::ZigzagCornrows,
        BraidStyle::Twists,
        BraidStyle::Locs,
        BraidStyle::Microlocs,
        BraidStyle::HighPonytail,
        BraidStyle::LowPonytail,
        BraidStyle::SidePonytail,
        BraidStyle::Pigtails,
        BraidStyle::Bun,
        BraidStyle::Chignon,
        BraidStyle::TopKnot,
        BraidStyle::ManBun,
        BraidStyle::SpaceBuns,
        BraidStyle::AfroPuff,
        BraidStyle::AfroPuffs,
        BraidStyle::HalfUp,
    ];

    /// The preset's name (snake case, as in JSON).
    pub fn name(self) -> &'static str {
        match self {
            BraidStyle::OnePlait => "one_plait",
            BraidStyle::TwoPlaits => "two_plaits",
            BraidStyle::BraidedPonytail => "braided_ponytail",
            BraidStyle::Fishtail => "fishtail",
            BraidStyle::FrenchBraid => "french_braid",
            BraidStyle::DutchBraid => "dutch_braid",
            BraidStyle::TwoFrenchBraids => "two_french_braids",
            BraidStyle::TwoDutchBraids => "two_dutch_braids",
            BraidStyle::BoxBraids => "box_braids",
            BraidStyle::MicroBraids => "micro_braids",
            BraidStyle::Cornrows => "cornrows",
            BraidStyle::CurvedCornrows => "curved_cornrows",
            BraidStyle::ZigzagCornrows => "zigzag_cornrows",
            BraidStyle::Twists => "twists",
            BraidStyle::Locs => "locs",
            BraidStyle::Microlocs => "microlocs",
            BraidStyle::HighPonytail => "high_ponytail",
            BraidStyle::LowPonytail => "low_ponytail",
            BraidStyle::SidePonytail => "side_ponytail",
            BraidStyle::Pigtails => "pigtails",
            BraidStyle::Bun => "bun",
            BraidStyle::Chignon => "chignon",
            BraidStyle::TopKnot => "top_knot",
            BraidStyle::ManBun => "man_bun",
            BraidStyle::SpaceBuns => "space_buns",
            BraidStyle::AfroPuff => "afro_puff",
            BraidStyle::AfroPuffs => "afro_puffs",
            BraidStyle::HalfUp => "half_up",
        }
    }

    /// The style named `name` ([`BraidStyle::name`]).
    pub fn from_name(name: &str) -> Option<BraidStyle> {
        BraidStyle::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Styles whose hair is gathered to a tie point (the rest braid, twist or lock it where
    /// it grows).
    pub fn is_tied(self) -> bool {
        use BraidStyle::*;
        matches!(
            self,
            OnePlait
                | TwoPlaits
                | BraidedPonytail
                | Fishtail
                | HighPonytail
                | LowPonytail
                | SidePonytail
                | Pigtails
                | Bun
                | Chignon
                | TopKnot
                | ManBun
                | SpaceBuns
                | AfroPuff
                | AfroPuffs
                | HalfUp
        )
    }
}

/// The operator's parameters: which style, how thick its braids / locs / tails are
/// relative to the style's own (1 = as the style has them), and how curly the hair is
/// (0 straight .. 1 coily; a puff's size follows it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Braid {
    pub style: BraidStyle,
    pub thickness: f32,
    pub curl: f32,
}

impl Braid {
    pub fn new(style: BraidStyle) -> Braid {
        Braid { style, thickness: 1.0, curl: 0.0 }
    }
}

/// Words that scale the braids / locs / tails: phrase → thickness factor.
pub const THICKNESS_WORDS: &[(&str, f32)] = &[
    ("jumbo", 1.6),
    ("chunky", 1.4),
    ("thick", 1.3),
    ("big", 1.3),
    ("large", 1.3),
    ("small", 0.75),
    ("thin", 0.7),
    ("skinny", 0.7),
    ("tiny", 0.6),
];

pub const BRAID_WORDS: &[(&str, BraidStyle)] = &[
    // Free plaits.
    ("braid", BraidStyle::OnePlait),
    ("braids", BraidStyle::TwoPlaits),
    ("braided", BraidStyle::OnePlait),
    ("plait", BraidStyle::OnePlait),
    ("plaited", BraidStyle::OnePlait),
    ("single braid", BraidStyle::OnePlait),
    ("one braid", BraidStyle::OnePlait),
    ("long braid", BraidStyle::OnePlait),
    ("braid down the back", BraidStyle::OnePlait),
    ("two braids", BraidStyle::TwoPlaits),
    ("two plaits", BraidStyle::TwoPlaits),
    ("plaits", BraidStyle::TwoPlaits),
    ("double braids", BraidStyle::TwoPlaits),
    ("braided pigtails", BraidStyle::TwoPlaits),
    ("pigtail braids", BraidStyle::TwoPlaits),
    ("braided ponytail", BraidStyle::BraidedPonytail),
    ("ponytail braid", BraidStyle::BraidedPonytail),
    ("fishtail", BraidStyle::Fishtail),
    ("fishtail braid", BraidStyle::Fishtail),
    ("herringbone braid", BraidStyle::Fishtail),
    // On the scalp.
    ("french braid", BraidStyle::FrenchBraid),
    ("french plait", BraidStyle::FrenchBraid),
    ("french braided", BraidStyle::FrenchBraid),
    ("dutch braid", BraidStyle::DutchBraid),
    ("dutch braided", BraidStyle::DutchBraid),
    ("two french braids", BraidStyle::TwoFrenchBraids),
    ("french braids", BraidStyle::TwoFrenchBraids),
    ("french pigtails", BraidStyle::TwoFrenchBraids),
    ("two dutch braids", BraidStyle::TwoDutchBraids),
    ("dutch braids", BraidStyle::TwoDutchBraids),
    ("boxer braids", BraidStyle::TwoDutchBraids),
    ("cornrows", BraidStyle::Cornrows),
    ("cornrow", BraidStyle::Cornrows),
    ("cornrowed", BraidStyle::Cornrows),
    ("corn rows", BraidStyle::Cornrows),
    ("straight back cornrows", BraidStyle::Cornrows),
    ("straight-back cornrows", BraidStyle::Cornrows),
    ("feed in braids", BraidStyle::Cornrows),
    ("feed-in braids", BraidStyle::Cornrows),
    ("ghana braids", BraidStyle::Cornrows),
    ("curved cornrows", BraidStyle::CurvedCornrows),
    ("lemonade braids", BraidStyle::CurvedCornrows),
    ("zig zag cornrows", BraidStyle::ZigzagCornrows),
    ("zigzag cornrows", BraidStyle::ZigzagCornrows),
    ("zig-zag cornrows", BraidStyle::ZigzagCornrows),
    // Parted grids.
    ("box braids", BraidStyle::BoxBraids),
    ("knotless braids", BraidStyle::BoxBraids),
    ("knotless box braids", BraidStyle::BoxBraids),
    ("goddess braids", BraidStyle::BoxBraids),
    ("micro braids", BraidStyle::MicroBraids),
    ("microbraids", BraidStyle::MicroBraids),
    ("twists", BraidStyle::Twists),
    ("two strand twists", BraidStyle::Twists),
    ("two-strand twists", BraidStyle::Twists),
    ("senegalese twists", BraidStyle::Twists),
    ("passion twists", BraidStyle::Twists),
    ("rope twists", BraidStyle::Twists),
    ("locs", BraidStyle::Locs),
    ("dreadlocks", BraidStyle::Locs),
    ("dreads", BraidStyle::Locs),
    ("dread locks", BraidStyle::Locs),
    ("faux locs", BraidStyle::Locs),
    ("freeform locs", BraidStyle::Locs),
    ("sisterlocks", BraidStyle::Microlocs),
    ("microlocs", BraidStyle::Microlocs),
    ("micro locs", BraidStyle::Microlocs),
    // Ties.
    ("ponytail", BraidStyle::HighPonytail),
    ("pony tail", BraidStyle::HighPonytail),
    ("high ponytail", BraidStyle::HighPonytail),
    ("low ponytail", BraidStyle::LowPonytail),
    ("side ponytail", BraidStyle::SidePonytail),
    ("pigtails", BraidStyle::Pigtails),
    ("bunches", BraidStyle::Pigtails),
    ("two ponytails", BraidStyle::Pigtails),
    ("bun", BraidStyle::Bun),
    ("messy bun", BraidStyle::Bun),
    ("high bun", BraidStyle::Bun),
    ("chignon", BraidStyle::Chignon),
    ("low bun", BraidStyle::Chignon),
    ("top knot", BraidStyle::TopKnot),
    ("topknot", BraidStyle::TopKnot),
    ("man bun", BraidStyle::ManBun),
    ("manbun", BraidStyle::ManBun),
    ("space buns", BraidStyle::SpaceBuns),
    ("two buns", BraidStyle::SpaceBuns),
    ("double buns", BraidStyle::SpaceBuns),
    ("afro puff", BraidStyle::AfroPuff),
    ("puff", BraidStyle::AfroPuff),
    ("afro puffs", BraidStyle::AfroPuffs),
    ("two afro puffs", BraidStyle::AfroPuffs),
    ("puffs", BraidStyle::AfroPuffs),
    ("half up", BraidStyle::HalfUp),
    ("half-up", BraidStyle::HalfUp),
    ("half up half down", BraidStyle::HalfUp),
    ("half-up half-down", BraidStyle::HalfUp),
];

/// The style a phrase names, if any.
pub fn style_for(phrase: &str) -> Option<BraidStyle> {
    BRAID_WORDS.iter().find(|(p, _)| *p == phrase).map(|(_, s)| *s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phrases_are_unique_lower_case_and_every_style_has_words() {
        let mut seen = std::collections::BTreeSet::new();
        for (p, _) in BRAID_WORDS {
            assert!(seen.insert(*p), "{p} twice");
            assert_eq!(p.to_lowercase(), *p);
        }
        for s in BraidStyle::ALL {
            assert!(BRAID_WORDS.iter().any(|(_, x)| *x == s), "{s:?} has no words");
            assert_eq!(BraidStyle::from_name(s.name()), Some(s));
        }
        assert_eq!(style_for("box braids"), Some(BraidStyle::BoxBraids));
        assert_eq!(style_for("mullet"), None);
        let json = serde_json::to_string(&Braid::new(BraidStyle::ZigzagCornrows)).unwrap();
        assert!(json.contains("zigzag_cornrows"), "{json}");
    }
}
