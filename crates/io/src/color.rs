//! Colour spaces. USD's `displayColor` is linear RGB; most colour pickers, prompts and
//! image files speak sRGB. Every API in this crate that takes colours says which one it
//! has through [`ColorSpace`], and writers convert where a format needs the other.

/// The transfer function a colour triple is encoded with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorSpace {
    /// sRGB-encoded (gamma) values in `[0, 1]`, as in 8-bit images and colour pickers.
    Srgb,
    /// Linear-light RGB with sRGB primaries, as USD, renderers and shading expect.
    Linear,
}

/// sRGB-encoded channel value → linear (IEC 61966-2-1 piecewise curve).
///
/// ```
/// use strandhead_io::srgb_to_linear;
/// assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
/// assert_eq!(srgb_to_linear(0.0), 0.0);
/// assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
/// ```
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear channel value → sRGB-encoded (inverse of [`srgb_to_linear`]).
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Converts an RGB triple from `from` to `to`.
pub fn convert_rgb(rgb: [f32; 3], from: ColorSpace, to: ColorSpace) -> [f32; 3] {
    match (from, to) {
        (ColorSpace::Srgb, ColorSpace::Linear) => rgb.map(srgb_to_linear),
        (ColorSpace::Linear, ColorSpace::Srgb) => rgb.map(linear_to_srgb),
        _ => rgb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_and_continuity() {
        for i in 0..=1000 {
            let c = i as f32 / 1000.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5, "{c}");
        }
        // The two pieces meet at the threshold.
        let t = 0.04045f32;
        assert!((t / 12.92 - ((t + 0.055) / 1.055).powf(2.4)).abs() < 1e-6);
        // Mid-grey in sRGB is much darker in linear light.
        assert!(srgb_to_linear(0.5) < 0.25);
    }
}
