//! Growth parameters: a groom composition resolved into the numbers the grower follows
//! (`strandhead styles` prints them).

use serde::Serialize;
pub use strandhead_spec::groom::Flow;
use strandhead_spec::groom::{groom_of, Fringe, Groom, Hairline, Zones};
use strandhead_spec::hair_words::{Curliness, HairSpec, LengthClass, Parting, Style};

/// Where the growth stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Cut {
    /// Each strand grows to its own length (length profile × spec length).
    Length,
    /// Strands end on a horizontal cut plane this far above the chin (metres; negative is
    /// below), raised at the back by `back_rise` for an A-line.
    Plane { above_chin: f32, back_rise: f32 },
}

/// The parameters of one hairstyle generator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StyleParams {
    pub style: Style,
    pub flow: Flow,
    pub cut: Cut,
    /// Angle between the hair and the scalp at the root (radians).
    pub lift: f32,
    /// Arc length over which a strand turns to follow the field (metres): stiffness.
    pub bend: f32,
    /// Weight of the downward pull once it has set in.
    pub gravity: f32,
    /// Arc length after which gravity acts fully (metres).
    pub gravity_after: f32,
    /// Length factor of hair rooted low on the sides and back relative to the top (1 = even).
    pub side_length: f32,
    /// Thickness the hair layer gains per metre a strand travels over the scalp (volume).
    pub layer_rate: f32,
    /// Maximum stand-off of the hair layer from the scalp (metres).
    pub max_layer: f32,
    /// Mean strands per clump, and how strongly tips gather to the clump's centre strand.
    pub clump_size: usize,
    pub clump_strength: f32,
    /// How the gathering grows along the strand: the pull at fraction t of the length is
    /// `clump_strength · t^clump_profile` (small = the clump closes early into a cone).
    pub clump_profile: f32,
    /// Per-clump length variation (± fraction): clumps of their own height (spikes).
    pub clump_length_spread: f32,
    /// Per-strand direction noise (messiness).
    pub noise: f32,
    /// Curl (helix) radius before per-strand variation (metres); the curl frequency is solved
    /// so the mean curvature meets the class's C_target.
    pub curl_radius: f32,
    /// Cross-section of the curl: 1 = round helix (curls, coils), small = planar waves.
    pub curl_roundness: f32,
    /// How tightly the curl is wound, as the helix radius over the largest radius the
    /// curvature target allows (1/κ). The target fixes the curvature, not the shape: near 1
    /// is a spring with a short pitch that shrinks the strand to a fraction of its length
    /// (coils), about 0.5 a stretched corkscrew (curls).
    pub coil: f32,
    /// Rounded volume (afro): strands stop where they leave an ellipsoid this many metres
    /// outside the skull, so the silhouette is a ball rather than a length profile.
    pub envelope: Option<f32>,
    /// Plane cuts: how much higher the hem is at the sides (x = ± skull radius) than in the
    /// middle of the back, in metres (a U-shaped hem; 0 = straight across).
    pub hem_curve: f32,
    /// Plane cuts: per-strand spread of where the hem falls (metres), so the tips feather
    /// instead of ending on one ruled line.
    pub hem_jitter: f32,
    /// Hanging hair drifts toward the vertical axis behind the neck by this much per metre
    /// it falls, so long hair narrows toward the tips the way it gathers over the back.
    pub taper: f32,
    /// Root density outside the hair strip, 0..1 (a mohawk's shaved sides have none).
    pub strip_half_width: Option<f32>,
    /// Hair may cover the forehead (bangs).
    pub fringe: bool,
    /// The fringe's shape when there is one.
    pub fringe_shape: Option<Fringe>,
    pub parting: Parting,
    pub length_class: LengthClass,
    /// Target mean strand length (metres, polyline).
    pub length_m: f32,
    pub curliness: Curliness,
    pub c_target: f32,
    pub volume: f32,
    pub frizz: f32,
    /// Per-zone length / flow / lift / volume / density.
    pub zones: Zones,
    /// The hairline's density field.
    pub hairline: Hairline,
}

impl StyleParams {
    /// True for styles whose hair stays over the head (short cuts, spikes, the afro's ball):
    /// there, a strand standing out from the head far more than its neighbours is a stray
    /// tuft. Hanging (plane-cut) and gathered (ponytail, bun) hair reaches away from the head
    /// by design.
    pub fn lies_on_head(&self) -> bool {
        self.cut == Cut::Length && !matches!(self.flow, Flow::Ponytail | Flow::Bun)
    }

    /// The growth parameters for a hair spec: its groom composition (its own, or its
    /// style's library preset) resolved.
    pub fn from_spec(spec: &HairSpec) -> StyleParams {
        StyleParams::from_groom(spec, &groom_of(spec))
    }

    /// The growth parameters of a composition: the layout's, then every operator's
    /// [`GroomOp::prepare`](crate::groom::GroomOp::prepare) in stack order.
    pub fn from_groom(spec: &HairSpec, g: &Groom) -> StyleParams {
        let lay = &g.layout;
        let mut p = StyleParams {
            style: Style::from_name(&g.preset).unwrap_or(spec.style),
            flow: lay.flow,
            cut: Cut::Length,
            lift: lay.lift,
            bend: lay.bend,
            gravity: lay.gravity,
            gravity_after: lay.gravity_after,
            side_length: lay.side_length,
            layer_rate: lay.layer_rate,
            max_layer: lay.max_layer,
            // Without a clump operator strands still share their combing noise in groups
            // of this size, but do not gather.
            clump_size: 20,
            clump_strength: 0.0,
            clump_profile: 1.5,
            clump_length_spread: 0.0,
            noise: lay.noise,
            curl_radius: 0.0,
            curl_roundness: 1.0,
            coil: 0.0,
            envelope: lay.envelope_m,
            hem_curve: 0.0,
            hem_jitter: 0.003,
            taper: lay.taper,
            strip_half_width: lay.strip.map(|s| s.half_width_m),
            fringe: false,
            fringe_shape: None,
            parting: lay.parting,
            length_class: spec.length,
            length_m: g.length_m,
            curliness: spec.curliness,
            c_target: g.c_target,
            volume: spec.volume,
            frizz: spec.frizz,
            zones: lay.zones,
            hairline: lay.hairline,
        };
        for op in &g.ops {
            crate::groom::op_impl(op).prepare(&mut p);
        }
        p
    }
}
