//! The groom composition: what a head of hair is made of, as data the prompt fills in and
//! the hair crate grows. Serialisable (JSON in `spec.json`, TOML in config files).
//!
//! A [`Groom`] has two parts, applied in order:
//!
//! 1. a [`GroomLayout`]: how hair grows out of the scalp before any operator touches it —
//!    the scalp [`Zone`]s (front hairline / fringe, top, crown, temples, sides, nape), each
//!    with a relative length, a flow direction and a lift; the hairline as a density field
//!    ([`Hairline`]: receding temples, widow's peak, thinning crown, horseshoe); and the
//!    combing physics (stiffness, gravity, volume layer) every zone shares;
//! 2. an ordered stack of [`Operator`]s, each with its parameters (clump, curl, frizz, cut,
//!    fringe, …). The hair crate runs them in order on the grown guides.
//!
//! # Adding an operator
//!
//! Add one variant to [`Operator`] with a parameter struct (serde, `Default` where a
//! sensible one exists) in a new file, and its `impl GroomOp` in a new file of the hair
//! crate plus one arm in that crate's dispatch (`strandhead_hair::groom::op_impl`). Nothing
//! else needs to change: the stack is data.
//!
//! This module knows numbers only (no text parsing: [`crate::hair_words`] and the style-word
//! tables build compositions; no geometry: the hair crate interprets the fields). Lengths are
//! metres, angles radians; "left" is the avatar's left (+x).

#[cfg(test)]
use crate::hair_words::Style;
use crate::hair_words::{HairSpec, Parting};
use serde::{Deserialize, Serialize};

/// A whole groom: layout + operator stack (+ colour effects, applied after the geometry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Groom {
    /// Name of the preset this composition started from (a library style, e.g. `"bob"`), for
    /// reports; the fields below are what is grown.
    pub preset: String,
    /// Mean strand length the layout aims at (metres, polyline length of the guide).
    pub length_m: f32,
    /// The paper's mean-curvature target C_target that the curl is solved to meet.
    pub c_target: f32,
    pub layout: GroomLayout,
    /// Operators, run in order on the guides.
    pub ops: Vec<Operator>,
}

/// The scalp zones a groom is laid out by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Zone {
    /// The front hairline, where a fringe grows from.
    Fringe,
    /// The top of the head behind the front hairline.
    Top,
    /// The back of the top (around the whorl).
    Crown,
    /// In front of and above the ears, at the front corners of the hairline.
    Temples,
    /// Above and behind the ears.
    Sides,
    /// The back below the occipital bone.
    Nape,
}

impl Zone {
    pub const ALL: [Zone; 6] = [Zone::Fringe, Zone::Top, Zone::Crown, Zone::Temples, Zone::Sides, Zone::Nape];

    pub fn name(self) -> &'static str {
        match self {
            Zone::Fringe => "fringe",
            Zone::Top => "top",
            Zone::Crown => "crown",
            Zone::Temples => "temples",
            Zone::Sides => "sides",
            Zone::Nape => "nape",
        }
    }
}

/// How the hair of a zone is combed: the direction field its strands are integrated along.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Flow {
    /// Away from a whorl at the back of the crown (short cuts); the front lifts into a
    /// small quiff instead of falling into the face.
    Whorl,
    /// Away from the layout's parting over the top, then down (bobs, long hair).
    Parting,
    /// Straight back over the top, then down the back (slicked back, swept back).
    Back,
    /// Forward over the forehead and down (a fringe, a Caesar, a bowl).
    Forward,
    /// All across to one side (side-swept); the side is the parting's, left without one.
    Side,
    /// Along the scalp normal, stiff (spiked up, a mohawk's crest).
    Up,
    /// Radially out of the skull centre (an afro's ball).
    Radial,
    /// Gathered to a tie at the back of the head, then a tail falls from it (ponytail).
    /// Kept as a layout flow until a tie operator replaces it.
    Ponytail,
    /// Gathered to a tie at the top back, then wound into a ball (bun).
    Bun,
}

/// One zone's hair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ZoneSpec {
    /// Length relative to the groom's `length_m` (1 = as long as the groom says; a mullet's
    /// nape is 3). Cuts ([`Cut`]) may shorten further.
    pub length: f32,
    /// Combing direction; `None` takes the layout's `flow`.
    pub flow: Option<Flow>,
    /// Root lift relative to the layout's `lift` (1 = the same; 2 = standing up more).
    pub lift: f32,
    /// Volume relative to the layout's layer (1 = the same).
    pub volume: f32,
    /// Root density factor, 0..1 (0 = nothing grows there: a mohawk's shaved sides).
    pub density: f32,
}

impl Default for ZoneSpec {
    fn default() -> Self {
        ZoneSpec { length: 1.0, flow: None, lift: 1.0, volume: 1.0, density: 1.0 }
    }
}

/// The six zones of a layout.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Zones {
    pub fringe: ZoneSpec,
    pub top: ZoneSpec,
    pub crown: ZoneSpec,
    pub temples: ZoneSpec,
    pub sides: ZoneSpec,
    pub nape: ZoneSpec,
}

impl Zones {
    pub fn get(&self, z: Zone) -> &ZoneSpec {
        match z {
            Zone::Fringe => &self.fringe,
            Zone::Top => &self.top,
            Zone::Crown => &self.crown,
            Zone::Temples => &self.temples,
            Zone::Sides => &self.sides,
            Zone::Nape => &self.nape,
        }
    }
    pub fn get_mut(&mut self, z: Zone) -> &mut ZoneSpec {
        match z {
            Zone::Fringe => &mut self.fringe,
            Zone::Top => &mut self.top,
            Zone::Crown => &mut self.crown,
            Zone::Temples => &mut self.temples,
            Zone::Sides => &mut self.sides,
            Zone::Nape => &mut self.nape,
        }
    }
}

/// The hairline as a density field over the scalp: how far the front edge has moved and
/// where the hair thins. All zero is a full, young hairline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Hairline {
    /// The whole front hairline moved back, metres along the scalp.
    pub recession_m: f32,
    /// The temples moved back further than the centre (an M), metres.
    pub temple_recession_m: f32,
    /// A V at the centre of the front hairline, reaching this far forward of the line
    /// (metres; it grows back into a receded front).
    pub widows_peak_m: f32,
    /// Density lost in a disc at the crown, 0 (none) .. 1 (bald there).
    pub crown_thinning: f32,
    /// Radius of that disc (metres).
    pub crown_radius_m: f32,
    /// Bald on top with hair on the sides and back (the horseshoe): 0 none .. 1 bald top.
    pub horseshoe: f32,
}

/// A strip of hair from front to nape with nothing outside it (a mohawk).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Strip {
    /// Half the strip's width (metres).
    pub half_width_m: f32,
}

/// How hair grows out of the scalp before the operators run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroomLayout {
    /// The default combing direction (zones may override it).
    pub flow: Flow,
    pub parting: Parting,
    pub zones: Zones,
    pub hairline: Hairline,
    pub strip: Option<Strip>,
    /// Angle between the hair and the scalp at the root (radians).
    pub lift: f32,
    /// Arc length over which a strand turns to follow the field (metres): stiffness.
    pub bend: f32,
    /// Weight of the downward pull once it has set in.
    pub gravity: f32,
    /// Arc length after which gravity acts fully (metres).
    pub gravity_after: f32,
    /// Length factor of hair rooted low on the sides and back relative to the top, as a
    /// smooth vertical profile (1 = even); the zones' lengths multiply it.
    pub side_length: f32,
    /// Thickness the hair layer gains per metre a strand travels over the scalp (volume).
    pub layer_rate: f32,
    /// Maximum stand-off of the hair layer from the scalp (metres).
    pub max_layer: f32,
    /// Per-strand direction noise while combing (messiness).
    pub noise: f32,
    /// Hanging hair drifts toward an axis behind the neck by this much per metre it falls.
    pub taper: f32,
    /// Rounded volume (afro): strands stop where they leave an ellipsoid this many metres
    /// outside the skull, so the silhouette is a ball.
    pub envelope_m: Option<f32>,
}

/// One step of the groom's operator stack. JSON: `{"op": "clump", "size": 20, ...}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Operator {
    Cut(Cut),
    Fringe(Fringe),
    Clump(Clump),
    Curl(Curl),
    Frizz(Frizz),
}

impl Operator {
    pub fn name(&self) -> &'static str {
        match self {
            Operator::Cut(_) => "cut",
            Operator::Fringe(_) => "fringe",
            Operator::Clump(_) => "clump",
            Operator::Curl(_) => "curl",
            Operator::Frizz(_) => "frizz",
        }
    }
}

/// Strands gather toward their clump's centre strand, more toward the tip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clump {
    /// Mean strands per clump.
    pub size: usize,
    /// How far a member moves toward the centre strand at the tip (0..1).
    pub tightness: f32,
    /// How the gathering grows along the strand: the pull at fraction t of the length is
    /// `tightness · t^profile` (small = the clump closes early into a cone, a spike).
    pub profile: f32,
    /// Share of strands that do not gather (strays), 0..1.
    pub strays: f32,
    /// Per-clump length variation (± fraction): clumps of their own height (spikes).
    pub length_spread: f32,
}

impl Default for Clump {
    fn default() -> Self {
        Clump { size: 20, tightness: 0.35, profile: 1.5, strays: 0.0, length_spread: 0.0 }
    }
}

/// How curl phases are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurlPhase {
    /// A smooth phase field over the scalp: neighbouring clumps nearly in step (waves that
    /// read as one surface, short hair).
    Field,
    /// Ringlets: one random phase per clump, every strand of the clump on the clump's helix.
    PerClump,
}

/// A helix (elliptic for waves) around each strand's centreline, shared by the clump.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curl {
    /// Helix radius before variation (metres); the frequency is solved per clump so the
    /// mean curvature meets the groom's C_target.
    pub radius_m: f32,
    /// Cross-section: 1 = round helix (curls, coils), small = planar waves.
    pub roundness: f32,
    /// Helix radius over the largest radius the curvature target allows: near 1 a tight
    /// spring (coils), about 0.5 a stretched corkscrew (curls).
    pub coil: f32,
    pub phase: CurlPhase,
    /// Amplitude of the phase field (radians) for [`CurlPhase::Field`].
    pub phase_field_amp: f32,
    /// Each strand's own phase offset on its clump's helix (± radians).
    pub phase_jitter: f32,
    /// Per-strand winding-rate spread (± fraction).
    pub omega_jitter: f32,
    /// Arc length over which the curl radius ramps in from the root (metres; capped at a
    /// fifth of the strand): strands leave the scalp straight, then curl.
    pub taper_in_m: f32,
}

impl Default for Curl {
    fn default() -> Self {
        Curl {
            radius_m: 0.006,
            roundness: 0.6,
            coil: 0.55,
            phase: CurlPhase::Field,
            phase_field_amp: 0.5 * std::f32::consts::PI,
            phase_jitter: 0.12,
            omega_jitter: 0.0,
            taper_in_m: 0.015,
        }
    }
}

/// Fine noise over each strand, growing toward the tip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frizz {
    /// Amplitude at the tip (metres).
    pub amount_m: f32,
    /// Wavelength along the strand (metres).
    pub wavelength_m: f32,
}

impl Default for Frizz {
    fn default() -> Self {
        Frizz { amount_m: 0.002, wavelength_m: 0.02 }
    }
}

/// How the ends are cut.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Hem {
    /// Each strand ends at its own (layout × length field) length.
    Length,
    /// Hanging hair ends on a cut plane `above_chin` metres above the chin (negative:
    /// below), raised at the back by `back_rise` (A-line), `curve` higher at the sides (a U),
    /// each strand's tip spread by `jitter` (feathered) — blunt when `jitter` is small.
    Plane { above_chin: f32, back_rise: f32, curve: f32, jitter: f32 },
}

/// A length field over the scalp (clipper work): the longest a strand rooted there may be.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LengthField {
    /// No limit.
    None,
    /// One clipper guard everywhere (metres).
    Clipper { guard_m: f32 },
    /// Sides and back graded from `bottom_m` at the band's lower edge to the top length at
    /// its upper edge; the band's edges are heights above the ear line as fractions of the
    /// skull radius (low fade ≈ 0..0.3, mid ≈ 0.2..0.6, high ≈ 0.5..0.9).
    Fade { bottom_m: f32, band_lo: f32, band_hi: f32 },
    /// A step: everything below `above_ear` (fraction of the skull radius above the ear
    /// line) on the sides and back at `side_m`.
    Undercut { side_m: f32, above_ear: f32 },
}

/// The cut: hem, length field, layers, texture and asymmetry of the ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cut {
    pub hem: Hem,
    pub field: LengthField,
    /// Layers: hair rooted higher is cut shorter, by this fraction at the crown (0 = one
    /// length).
    pub layers: f32,
    /// Point cutting: each tip shortened by a random fraction up to this (textured ends).
    pub point_cut: f32,
    /// One side longer: the avatar's left (+x) longer by this fraction, the right shorter
    /// (negative: the other way round).
    pub asymmetry: f32,
}

impl Default for Cut {
    fn default() -> Self {
        Cut { hem: Hem::Length, field: LengthField::None, layers: 0.0, point_cut: 0.0, asymmetry: 0.0 }
    }
}

/// The shape of a fringe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FringeKind {
    /// Straight across at or just above the brows, dense.
    Blunt,
    /// Parted in the centre, sweeping to both sides, longest at the ends.
    Curtain,
    /// Across the forehead to one side.
    SideSwept,
    /// Sparse and uneven.
    Wispy,
}

/// Hair from the front hairline falls over the forehead and is cut there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fringe {
    pub kind: FringeKind,
    /// Where the fringe ends above the eye centres (metres; the brows are ≈ 2 cm above).
    pub above_eyes_m: f32,
    /// Share of the fringe zone's roots that fall forward (1 = all; wispy is less).
    pub density: f32,
}

impl Default for Fringe {
    fn default() -> Self {
        Fringe { kind: FringeKind::Blunt, above_eyes_m: 0.022, density: 1.0 }
    }
}

impl Groom {
    /// The fringe operator, if the stack has one.
    pub fn fringe(&self) -> Option<&Fringe> {
        self.ops.iter().find_map(|o| match o {
            Operator::Fringe(f) => Some(f),
            _ => None,
        })
    }

    /// The first operator of a kind, mutably (by [`Operator::name`]).
    pub fn op_mut(&mut self, name: &str) -> Option<&mut Operator> {
        self.ops.iter_mut().find(|o| o.name() == name)
    }

    /// The library preset for a hair spec: today's hairstyles as compositions. The
    /// spec's length, curl target, parting, fringe, volume and frizz are applied on top.
    pub fn preset(spec: &HairSpec) -> Groom {
        crate::groom_presets::preset(spec)
    }
}

/// The composition a spec grows: its own when the parser made one, else the library
/// preset of its style.
pub fn groom_of(spec: &HairSpec) -> Groom {
    spec.groom.clone().unwrap_or_else(|| Groom::preset(spec))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_round_trips_through_json() {
        for style in Style::ALL {
            let g = Groom::preset(&HairSpec::for_style(style));
            let json = serde_json::to_string(&g).unwrap();
            let back: Groom = serde_json::from_str(&json).unwrap();
            assert_eq!(back, g, "{}", style.name());
        }
    }

    #[test]
    fn operators_are_tagged_by_name() {
        let op = Operator::Clump(Clump::default());
        let v: serde_json::Value = serde_json::to_value(&op).unwrap();
        assert_eq!(v["op"], "clump");
        assert_eq!(v["size"], 20);
        let bad = serde_json::from_str::<Operator>(r#"{"op":"teleport"}"#);
        assert!(bad.is_err());
    }
}
