//! USC-HairSalon `.data`: `int32 count`, then per strand `int32 n` and `n × 3` `float32`
//! (x, y, z), all little endian, nothing after the last strand.
//!
//! Strands with 0 or 1 points are kept (the dataset uses them for empty scalp roots), so
//! strand indices survive a round trip. The reader checks every count against the bytes
//! that remain before allocating anything, so hostile input cannot make it allocate more
//! than the file's own size.

use crate::error::Location;
use crate::IoError;
use glam::Vec3;
use strandhead_geom::StrandSet;

/// Parses `.data` bytes; `name` labels errors (usually the path).
///
/// ```
/// use strandhead_io::data;
/// let mut bytes = 1i32.to_le_bytes().to_vec();
/// bytes.extend(2i32.to_le_bytes());
/// for v in [0.0f32, 1.7, 0.0, 0.0, 1.6, 0.1] { bytes.extend(v.to_le_bytes()); }
/// let s = data::parse(&bytes, "hair.data").unwrap();
/// assert_eq!((s.num_strands(), s.num_points()), (1, 2));
/// assert!(data::parse(&bytes[..10], "hair.data").unwrap_err().to_string().contains("hair.data"));
/// ```
pub fn parse(bytes: &[u8], name: &str) -> Result<StrandSet, IoError> {
    let len = bytes.len() as u64;
    let read_i32 =
        |at: usize| -> Option<i32> { bytes.get(at..at + 4).map(|b| i32::from_le_bytes(b.try_into().unwrap())) };
    let count = read_i32(0).ok_or_else(|| {
        IoError::format(name, Location::Byte(0), format!("file is {len} bytes, too short for the int32 strand count"))
    })?;
    if count < 0 {
        return Err(IoError::format(name, Location::Byte(0), format!("strand count is negative ({count})")));
    }
    let count = count as u64;
    // Every strand needs at least its 4-byte point count.
    let remaining = len - 4;
    if count > remaining / 4 {
        return Err(IoError::format(
            name,
            Location::Byte(0),
            format!("strand count {count} needs at least {} bytes but only {remaining} follow", count * 4),
        ));
    }
    let count = count as usize;
    let mut points: Vec<Vec3> = Vec::new();
    let mut offsets: Vec<usize> = Vec::with_capacity(count + 1);
    offsets.push(0);
    let mut at = 4usize;
    for s in 0..count {
        let n = read_i32(at).ok_or_else(|| {
            IoError::format(
                name,
                Location::Strand { strand: s, byte: Some(at as u64) },
                format!("file ends before the point count of strand {s} of {count}"),
            )
        })?;
        if n < 0 {
            return Err(IoError::format(
                name,
                Location::Strand { strand: s, byte: Some(at as u64) },
                format!("point count is negative ({n})"),
            ));
        }
        let body = at as u64 + 4;
        let need = n as u64 * 12;
        if need > len - body {
            return Err(IoError::format(
                name,
                Location::Strand { strand: s, byte: Some(at as u64) },
                format!("{n} points need {need} bytes but only {} remain", len - body),
            ));
        }
        let body = body as usize;
        points.reserve(n as usize);
        for j in 0..n as usize {
            let o = body + 12 * j;
            let f = |k: usize| f32::from_le_bytes(bytes[o + 4 * k..o + 4 * k + 4].try_into().unwrap());
            let p = Vec3::new(f(0), f(1), f(2));
            if !p.is_finite() {
                return Err(IoError::format(
                    name,
                    Location::Point { strand: s, point: j, byte: Some(o as u64) },
                    format!("coordinate is not finite ({}, {}, {})", p.x, p.y, p.z),
                ));
            }
            points.push(p);
        }
        at = body + need as usize;
        offsets.push(points.len());
    }
    if at != bytes.len() {
        return Err(IoError::format(
            name,
            Location::Byte(at as u64),
            format!("{} unexpected bytes after the last of {count} strands", bytes.len() - at),
        ));
    }
    // Offsets were built in order from the points themselves, so this cannot fail; map
    // the impossible case to an error rather than a panic anyway.
    StrandSet::from_parts(points, offsets).map_err(|e| IoError::format(name, Location::File, e.to_string()))
}

/// Encodes strands as `.data` bytes; `name` labels errors. Fails on non-finite points or
/// counts that do not fit in an int32.
pub fn encode(strands: &StrandSet, name: &str) -> Result<Vec<u8>, IoError> {
    strands.check_finite().map_err(|e| IoError::invalid(name, e.to_string()))?;
    let count = i32::try_from(strands.num_strands())
        .map_err(|_| IoError::invalid(name, format!("{} strands do not fit an int32 count", strands.num_strands())))?;
    let mut out = Vec::with_capacity(4 + 4 * strands.num_strands() + 12 * strands.num_points());
    out.extend_from_slice(&count.to_le_bytes());
    for (i, s) in strands.iter().enumerate() {
        let n = i32::try_from(s.len())
            .map_err(|_| IoError::invalid(name, format!("strand {i} has {} points, more than an int32", s.len())))?;
        out.extend_from_slice(&n.to_le_bytes());
        for p in s {
            for v in p.to_array() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> StrandSet {
        let mut s = StrandSet::new();
        s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.01, 1.65, 0.02), Vec3::new(0.02, 1.6, 0.05)]);
        s.push_strand(&[]);
        s.push_strand(&[Vec3::new(-0.1, 1.75, -0.02)]);
        s.push_strand(&[Vec3::new(0.1, 1.7, 0.0), Vec3::new(0.1, 1.5, 0.0)]);
        s
    }

    #[test]
    fn round_trip_keeps_empty_and_single_point_strands() {
        let s = sample();
        let bytes = encode(&s, "t").unwrap();
        assert_eq!(bytes.len(), 4 + 4 * 4 + 12 * 6);
        let back = parse(&bytes, "t").unwrap();
        assert_eq!(back, s);
        assert_eq!(back.offsets(), &[0, 3, 3, 4, 6]);
        assert_eq!(encode(&back, "t").unwrap(), bytes);
    }

    fn err(bytes: &[u8]) -> String {
        parse(bytes, "bad.data").unwrap_err().to_string()
    }

    #[test]
    fn truncated_files_name_the_strand_and_offset() {
        let bytes = encode(&sample(), "t").unwrap();
        assert!(err(&bytes[..2]).contains("too short"));
        // Cut inside strand 0's points.
        let e = err(&bytes[..20]);
        assert!(e.starts_with("bad.data: strand 0 (byte 4)"), "{e}");
        // Cut inside strand 3's count (strand 3 starts at 4 + 40 + 4 + 16 = 64).
        let e = err(&bytes[..66]);
        assert!(e.contains("strand 3 (byte 64)") && e.contains("ends before the point count"), "{e}");
        // Every truncation is an error, none panics.
        for cut in 0..bytes.len() {
            assert!(parse(&bytes[..cut], "t").is_err(), "cut {cut}");
        }
    }

    #[test]
    fn trailing_bytes_are_rejected() {
        let mut bytes = encode(&sample(), "t").unwrap();
        let end = bytes.len();
        bytes.extend_from_slice(&[0, 0, 0]);
        let e = err(&bytes);
        assert!(e.contains(&format!("byte {end}")) && e.contains("3 unexpected bytes"), "{e}");
    }

    #[test]
    fn negative_and_absurd_counts() {
        let e = err(&(-5i32).to_le_bytes());
        assert!(e.contains("negative"), "{e}");
        // 2^31 - 1 strands announced in an 8-byte file: refused before allocating.
        let mut b = i32::MAX.to_le_bytes().to_vec();
        b.extend(0i32.to_le_bytes());
        let e = err(&b);
        assert!(e.contains("strand count 2147483647"), "{e}");
        // One strand claiming 2^31 - 1 points.
        let mut b = 1i32.to_le_bytes().to_vec();
        b.extend(i32::MAX.to_le_bytes());
        b.extend([0u8; 12]);
        let e = err(&b);
        assert!(e.contains("strand 0 (byte 4)") && e.contains("2147483647 points"), "{e}");
        let mut b = 1i32.to_le_bytes().to_vec();
        b.extend((-1i32).to_le_bytes());
        assert!(err(&b).contains("negative (-1)"));
    }

    #[test]
    fn non_finite_coordinates_name_strand_and_point() {
        let mut s = sample();
        let bytes = encode(&s, "t").unwrap();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut b = bytes.clone();
            // Strand 3, point 1, y: offset 64 + 4 + 12 + 4.
            b[84..88].copy_from_slice(&bad.to_le_bytes());
            let e = err(&b);
            assert!(e.contains("strand 3, point 1 (byte 80)") && e.contains("not finite"), "{e}");
        }
        s.points_mut()[0].x = f32::NAN;
        assert!(encode(&s, "out.data").unwrap_err().to_string().contains("strand 0, point 0"));
    }

    #[test]
    fn empty_file_of_zero_strands() {
        let s = parse(&0i32.to_le_bytes(), "t").unwrap();
        assert!(s.is_empty());
    }
}
