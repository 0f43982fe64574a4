//! The hairstyle library as [`Groom`] presets: each named style is a layout plus an
//! operator stack. The numbers are the tuned ones of the former per-style generators, so a
//! preset grows the same hair they did; prompt words then edit the composition.

use crate::groom::*;
use crate::hair_words::{HairSpec, LengthClass, Style};

/// Layout every preset starts from (a short men's cut, combed from a whorl).
fn base_layout(spec: &HairSpec) -> GroomLayout {
    GroomLayout {
        flow: Flow::Whorl,
        parting: spec.parting,
        zones: Zones::default(),
        hairline: Hairline::default(),
        strip: None,
        lift: 0.45,
        bend: 0.02,
        gravity: 0.3,
        gravity_after: 0.03,
        side_length: 0.6,
        layer_rate: 0.08,
        max_layer: 0.012,
        noise: 0.12,
        taper: 0.0,
        envelope_m: None,
    }
}

/// The hem of hanging hair for a length class: a bob's is blunt at the chin, longer hair
/// gets a U-shaped, feathered hem.
fn hanging_hem(class: LengthClass) -> Hem {
    match class {
        LengthClass::Chin => Hem::Plane { above_chin: 0.01, back_rise: 0.03, curve: 0.0, jitter: 0.003 },
        LengthClass::Shoulder => Hem::Plane { above_chin: -0.085, back_rise: 0.0, curve: 0.02, jitter: 0.01 },
        _ => Hem::Plane { above_chin: -0.27, back_rise: -0.03, curve: 0.06, jitter: 0.02 },
    }
}

/// The library preset for `spec.style`, with the spec's length, curl target, parting,
/// fringe, volume and frizz applied.
pub(crate) fn preset(spec: &HairSpec) -> Groom {
    let mut lay = base_layout(spec);
    let mut cut = Cut::default();
    let mut clump = Clump::default();
    let mut curl = Curl::default();
    match spec.style {
        Style::Bald | Style::Crew => {
            if spec.style == Style::Crew {
                lay.side_length = 0.45;
                lay.lift = 0.55;
            }
        }
        Style::BuzzCut => {
            lay.lift = 0.22;
            lay.bend = 0.015;
            lay.side_length = 0.8;
            lay.gravity = 0.0;
            lay.layer_rate = 0.0;
            lay.max_layer = 0.0;
            clump.tightness = 0.0;
            lay.noise = 0.02;
            // The short strand's wave lies in the scalp's tangent plane (a round helix dips
            // toward the skin by its radius), and as a fine ripple rather than an S that
            // crosses its neighbours (the skin then shows through as speckles).
            curl.roundness = 0.2;
            curl.coil = 0.1;
        }
        Style::Spiky => {
            lay.flow = Flow::Up;
            lay.lift = 1.2;
            lay.bend = 0.08;
            lay.gravity = 0.0;
            lay.side_length = 0.45;
            // Spikes: clumps that close early into cones, each of its own height.
            clump = Clump { size: 18, tightness: 0.92, profile: 0.8, strays: 0.0, length_spread: 0.15 };
            lay.noise = 0.06;
        }
        Style::Mohawk => {
            lay.flow = Flow::Up;
            lay.lift = 1.3;
            lay.bend = 0.1;
            lay.gravity = 0.0;
            lay.side_length = 0.85;
            // A ragged crest: clumps gather early and stand at their own heights.
            clump = Clump { size: 16, tightness: 0.75, profile: 1.0, strays: 0.0, length_spread: 0.12 };
            lay.noise = 0.05;
            lay.strip = Some(Strip { half_width_m: 0.022 });
        }
        Style::SlickedBack => {
            lay.flow = Flow::Back;
            lay.lift = 0.25;
            lay.bend = 0.025;
            lay.gravity = 0.15;
            lay.side_length = 0.55;
            lay.layer_rate = 0.05;
            lay.max_layer = 0.006;
            clump.tightness = 0.2;
            lay.noise = 0.04;
        }
        Style::SideSwept => {
            lay.flow = Flow::Side;
            lay.lift = 0.35;
            lay.side_length = 0.55;
            clump.tightness = 0.3;
        }
        Style::Tousled => {
            lay.lift = 0.6;
            lay.side_length = 0.65;
            clump.size = 12;
            clump.tightness = 0.55;
            lay.noise = 0.35;
        }
        Style::Pixie => {
            lay.side_length = 0.55;
            lay.lift = 0.4;
            clump.tightness = 0.45;
            lay.noise = 0.15;
        }
        Style::Bob | Style::ShoulderLength | Style::LongStraight | Style::LongWavy => {
            lay.flow = Flow::Parting;
            cut.hem = hanging_hem(spec.length);
            lay.lift = 0.3;
            lay.bend = 0.02;
            lay.gravity = 1.0;
            lay.gravity_after = 0.02;
            lay.side_length = 1.0;
            clump.size = 24;
            clump.tightness = 0.35;
            lay.noise = 0.06;
            curl.radius_m = 0.012;
            curl.roundness = 0.35;
            lay.taper = match spec.length {
                LengthClass::Chin => 0.0,
                LengthClass::Shoulder => 0.04,
                _ => 0.07,
            };
        }
        Style::Curly | Style::TightCurls => {
            let tight = spec.style == Style::TightCurls;
            if spec.length >= LengthClass::Chin {
                lay.flow = Flow::Parting;
                cut.hem = match hanging_hem(spec.length) {
                    Hem::Plane { above_chin, back_rise, .. } => {
                        Hem::Plane { above_chin, back_rise, curve: 0.0, jitter: 0.015 }
                    }
                    h => h,
                };
                lay.gravity = if tight { 0.5 } else { 0.8 };
                lay.side_length = 1.0;
                lay.taper = 0.05;
            } else {
                lay.lift = if tight { 0.9 } else { 0.6 };
                lay.side_length = 0.7;
            }
            curl.roundness = if tight { 1.0 } else { 0.85 };
            if tight {
                // Coils: each strand its own tight spring, standing out from the scalp
                // (coily hair shrinks and builds volume instead of lying down).
                clump.size = 8;
                clump.tightness = 0.15;
                curl.radius_m = 0.004;
                curl.coil = 0.88;
                lay.max_layer = 0.04;
                lay.layer_rate = 0.35;
            } else {
                // Curls: strands gather into ringlets, looser corkscrews that lie closer.
                clump.size = 16;
                clump.tightness = 0.55;
                curl.radius_m = 0.008;
                curl.coil = 0.5;
                lay.max_layer = 0.025;
                lay.layer_rate = 0.18;
            }
        }
        Style::Afro => {
            lay.flow = Flow::Radial;
            // A ball around the head; its thickness follows the asked length (the strands
            // are longer than the thickness: they coil).
            lay.envelope_m = Some(0.5 * spec.length_m);
            lay.lift = 1.2;
            lay.bend = 0.03;
            lay.gravity = 0.0;
            lay.side_length = 0.8;
            clump.size = 10;
            clump.tightness = 0.3;
            // Strands that are not parallel keep in-step coils from lining up into bands.
            lay.noise = 0.32;
            curl.radius_m = 0.004;
            curl.roundness = 1.0;
            curl.coil = 0.85;
            // Coils in step over a whole side of the head read as rings: a phase field that
            // turns faster, more phase of each coil's own, and winding rates that drift.
            curl.phase_field_amp = 0.6 * std::f32::consts::PI;
            curl.phase_jitter = 0.2;
            curl.omega_jitter = 0.02;
        }
        Style::Ponytail | Style::Bun => {
            let pony = spec.style == Style::Ponytail;
            lay.flow = if pony { Flow::Ponytail } else { Flow::Bun };
            lay.lift = 0.15;
            lay.bend = 0.015;
            // Combed up to the band; the tail hangs by its own path.
            lay.gravity = 0.0;
            lay.side_length = 1.0;
            lay.layer_rate = 0.02;
            lay.max_layer = 0.004;
            // The bundle is the clump: clumping by point index would tear strands that
            // reach the tie at different distances.
            clump.tightness = 0.0;
            lay.noise = if pony { 0.05 } else { 0.04 };
            curl.radius_m = if pony { 0.01 } else { 0.006 };
            curl.roundness = 0.4;
        }
    }
    // Volume scales the layer the hair builds over the scalp; messiness the noise.
    lay.layer_rate *= spec.volume;
    lay.max_layer *= spec.volume;
    lay.noise *= spec.frizz;
    if let Some(t) = lay.envelope_m.as_mut() {
        *t *= spec.volume.sqrt();
    }
    let mut ops = vec![Operator::Cut(cut)];
    if spec.fringe {
        ops.push(Operator::Fringe(Fringe::default()));
    }
    ops.push(Operator::Clump(clump));
    ops.push(Operator::Curl(curl));
    Groom { preset: spec.style.name().to_string(), length_m: spec.length_m, c_target: spec.c_target, layout: lay, ops }
}
