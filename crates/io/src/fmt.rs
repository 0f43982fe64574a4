//! Deterministic, round-trip-exact number formatting for the text formats.
//!
//! `f32` values are written with Rust's shortest representation that parses back to the
//! identical bit pattern (`{}`), switching to the equally exact scientific form (`{:e}`) for
//! magnitudes below 1e-5 or at least 1e7 so tiny and huge numbers stay short. The output
//! depends only on the value, never on locale or platform.

use std::fmt::Write;

/// Appends `v` to `out` (see the module docs for the exact format).
pub fn push_f32(out: &mut String, v: f32) {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e7).contains(&a) {
        let _ = write!(out, "{v:e}");
    } else {
        let _ = write!(out, "{v}");
    }
}

/// `v` formatted as by [`push_f32`].
pub fn f32_str(v: f32) -> String {
    let mut s = String::new();
    push_f32(&mut s, v);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_bit_exactly() {
        let samples = [0.0f32, -0.0, 1.0, 1.7, -0.12345679, 1e-7, 3.4028235e38, f32::MIN_POSITIVE, 1e-45, 123456.78];
        for v in samples {
            let s = f32_str(v);
            assert_eq!(s.parse::<f32>().unwrap().to_bits(), v.to_bits(), "{v} -> {s}");
        }
        let mut x = 0x1234_5678u32;
        for _ in 0..20000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let v = f32::from_bits(x);
            if v.is_finite() {
                let s = f32_str(v);
                assert_eq!(s.parse::<f32>().unwrap().to_bits(), v.to_bits(), "{s}");
                assert!(s.len() <= 16, "{s}");
            }
        }
        assert_eq!(f32_str(1.0), "1");
        assert_eq!(f32_str(1e-7), "1e-7");
    }
}
