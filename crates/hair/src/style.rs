//! Style parameters: what each hairstyle generator does, as numbers a user can read
//! (`strandhead styles` prints them) and the grower follows.

use serde::Serialize;
use strandhead_spec::hair_words::{Curliness, HairSpec, LengthClass, Parting, Style};

/// How hair is combed: the direction field the strands are integrated along.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flow {
    /// Away from a whorl at the back of the crown (short cuts); the front lifts into a
    /// small quiff instead of falling into the face.
    Whorl,
    /// Away from the parting over the top, then down (bobs, shoulder-length, long hair).
    Parting,
    /// Straight back over the top, then down the back (slicked-back).
    Back,
    /// All across to one side from a side parting (side-swept).
    Side,
    /// Along the scalp normal, stiff (spiky, mohawk).
    Up,
    /// Radially out of the skull centre (afro).
    Radial,
    /// Gathered to a tie point at the back of the head, then a tail falls from it.
    Ponytail,
    /// Gathered to a tie point at the top back, then wound into a ball.
    Bun,
}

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
    pub parting: Parting,
    pub length_class: LengthClass,
    /// Target mean strand length (metres, polyline).
    pub length_m: f32,
    pub curliness: Curliness,
    pub c_target: f32,
    pub volume: f32,
    pub frizz: f32,
}

impl StyleParams {
    /// True for styles whose hair stays over the head (short cuts, spikes, the afro's ball):
    /// there, a strand standing out from the head far more than its neighbours is a stray
    /// tuft. Hanging (plane-cut) and gathered (ponytail, bun) hair reaches away from the head
    /// by design.
    pub fn lies_on_head(&self) -> bool {
        self.cut == Cut::Length && !matches!(self.flow, Flow::Ponytail | Flow::Bun)
    }

    /// The generator parameters for a hair spec.
    pub fn from_spec(spec: &HairSpec) -> StyleParams {
        let mut p = StyleParams {
            style: spec.style,
            flow: Flow::Whorl,
            cut: Cut::Length,
            lift: 0.45,
            bend: 0.02,
            gravity: 0.3,
            gravity_after: 0.03,
            side_length: 0.6,
            layer_rate: 0.08,
            max_layer: 0.012,
            clump_size: 20,
            clump_strength: 0.35,
            clump_profile: 1.5,
            clump_length_spread: 0.0,
            noise: 0.12,
            curl_radius: 0.006,
            curl_roundness: 0.6,
            coil: 0.55,
            envelope: None,
            hem_curve: 0.0,
            hem_jitter: 0.003,
            taper: 0.0,
            strip_half_width: None,
            fringe: spec.fringe,
            parting: spec.parting,
            length_class: spec.length,
            length_m: spec.length_m,
            curliness: spec.curliness,
            c_target: spec.c_target,
            volume: spec.volume,
            frizz: spec.frizz,
        };
        let long_cut = |class: LengthClass| match class {
            LengthClass::Chin => Cut::Plane { above_chin: 0.01, back_rise: 0.03 },
            LengthClass::Shoulder => Cut::Plane { above_chin: -0.085, back_rise: 0.0 },
            _ => Cut::Plane { above_chin: -0.27, back_rise: -0.03 },
        };
        match spec.style {
            Style::Bald => {}
            Style::BuzzCut => {
                p.lift = 0.22;
                p.bend = 0.015;
                p.side_length = 0.8;
                p.gravity = 0.0;
                p.layer_rate = 0.0;
                p.max_layer = 0.0;
                p.clump_strength = 0.0;
                p.noise = 0.02;
                // The short strand's wave lies in the scalp's tangent plane: a round helix
                // dips toward the skin by its radius, and pushing those turns back out flattens them.
                p.curl_roundness = 0.2;
                // The class's curvature (C 0.02 is 2 rad of turning over a 1 cm strand) as a
                // fine ripple (±0.5 mm, ±17°) rather than an S of ±2.8 mm that swings ±50°:
                // those crossed their neighbours and the skin showed through as speckles.
                p.coil = 0.1;
            }
            Style::Crew => {
                p.side_length = 0.45;
                p.lift = 0.55;
            }
            Style::Spiky => {
                p.flow = Flow::Up;
                p.lift = 1.2;
                p.bend = 0.08;
                p.gravity = 0.0;
                p.side_length = 0.45;
                // Spikes: clumps that close early into cones, each of its own height.
                p.clump_size = 18;
                p.clump_strength = 0.92;
                p.clump_profile = 0.8;
                p.clump_length_spread = 0.15;
                p.noise = 0.06;
            }
            Style::Mohawk => {
                p.flow = Flow::Up;
                p.lift = 1.3;
                p.bend = 0.1;
                p.gravity = 0.0;
                p.side_length = 0.85;
                // Spiked crest: clumps gather early and stand at their own heights, so the
                // top is ragged instead of a flat-topped block.
                p.clump_size = 16;
                p.clump_strength = 0.75;
                p.clump_profile = 1.0;
                p.clump_length_spread = 0.12;
                p.noise = 0.05;
                p.strip_half_width = Some(0.022);
            }
            Style::SlickedBack => {
                p.flow = Flow::Back;
                p.lift = 0.25;
                p.bend = 0.025;
                p.gravity = 0.15;
                p.side_length = 0.55;
                p.layer_rate = 0.05;
                p.max_layer = 0.006;
                p.clump_strength = 0.2;
                p.noise = 0.04;
            }
            Style::SideSwept => {
                p.flow = Flow::Side;
                p.lift = 0.35;
                p.side_length = 0.55;
                p.clump_strength = 0.3;
            }
            Style::Tousled => {
                p.lift = 0.6;
                p.side_length = 0.65;
                p.clump_size = 12;
                p.clump_strength = 0.55;
                p.noise = 0.35;
            }
            Style::Pixie => {
                p.side_length = 0.55;
                p.lift = 0.4;
                p.clump_strength = 0.45;
                p.noise = 0.15;
            }
            Style::Bob | Style::ShoulderLength | Style::LongStraight | Style::LongWavy => {
                p.flow = Flow::Parting;
                p.cut = long_cut(spec.length);
                p.lift = 0.3;
                p.bend = 0.02;
                p.gravity = 1.0;
                p.gravity_after = 0.02;
                p.side_length = 1.0;
                p.clump_size = 24;
                p.clump_strength = 0.35;
                p.noise = 0.06;
                p.curl_radius = 0.012;
                p.curl_roundness = 0.35;
                // A bob is cut blunt; longer hair gets a U-shaped, feathered hem and gathers
                // toward the back as it falls.
                let (curve, jitter, taper) = match spec.length {
                    LengthClass::Chin => (0.0, 0.003, 0.0),
                    LengthClass::Shoulder => (0.02, 0.01, 0.04),
                    _ => (0.06, 0.02, 0.07),
                };
                p.hem_curve = curve;
                p.hem_jitter = jitter;
                p.taper = taper;
            }
            Style::Curly | Style::TightCurls => {
                let tight = spec.style == Style::TightCurls;
                if spec.length >= LengthClass::Chin {
                    p.flow = Flow::Parting;
                    p.cut = long_cut(spec.length);
                    p.gravity = if tight { 0.5 } else { 0.8 };
                    p.side_length = 1.0;
                    p.hem_jitter = 0.015;
                    p.taper = 0.05;
                } else {
                    p.lift = if tight { 0.9 } else { 0.6 };
                    p.side_length = 0.7;
                }
                p.curl_roundness = if tight { 1.0 } else { 0.85 };
                if tight {
                    // Coils: each strand its own tight spring, standing out from the scalp
                    // (coily hair shrinks and builds volume instead of lying down).
                    p.clump_size = 8;
                    p.clump_strength = 0.15;
                    p.curl_radius = 0.004;
                    p.coil = 0.88;
                    p.max_layer = 0.04;
                    p.layer_rate = 0.35;
                } else {
                    // Curls: strands gather into ringlets, looser corkscrews that lie closer.
                    p.clump_size = 16;
                    p.clump_strength = 0.55;
                    p.curl_radius = 0.008;
                    p.coil = 0.5;
                    p.max_layer = 0.025;
                    p.layer_rate = 0.18;
                }
            }
            Style::Afro => {
                p.flow = Flow::Radial;
                // A ball around the head; its thickness follows the asked length (the
                // strands are longer than the thickness: they coil).
                p.envelope = Some(0.5 * spec.length_m);
                p.lift = 1.2;
                p.bend = 0.03;
                p.gravity = 0.0;
                p.side_length = 0.8;
                p.clump_size = 10;
                p.clump_strength = 0.3;
                // Frizz: strands that are not parallel keep in-step coils from lining up
                // into bands.
                p.noise = 0.32;
                p.curl_radius = 0.004;
                p.curl_roundness = 1.0;
                p.coil = 0.85;
            }
            Style::Ponytail => {
                p.flow = Flow::Ponytail;
                p.lift = 0.15;
                p.bend = 0.015;
                // Combed up to the band; the tail hangs by its own path.
                p.gravity = 0.0;
                p.side_length = 1.0;
                p.layer_rate = 0.02;
                p.max_layer = 0.004;
                // The bundle is the clump: clumping by point index would tear strands that
                // reach the tie at different distances.
                p.clump_strength = 0.0;
                p.noise = 0.05;
                p.curl_radius = 0.01;
                p.curl_roundness = 0.4;
            }
            Style::Bun => {
                p.flow = Flow::Bun;
                p.lift = 0.15;
                p.bend = 0.015;
                p.gravity = 0.0;
                p.side_length = 1.0;
                p.layer_rate = 0.02;
                p.max_layer = 0.004;
                p.clump_strength = 0.0;
                p.noise = 0.04;
                p.curl_radius = 0.006;
                p.curl_roundness = 0.4;
            }
        }
        // Volume scales the layer the hair builds over the scalp; messiness the noise.
        p.layer_rate *= spec.volume;
        p.max_layer *= spec.volume;
        p.noise *= spec.frizz;
        if let Some(t) = p.envelope.as_mut() {
            *t *= spec.volume.sqrt();
        }
        p
    }
}
