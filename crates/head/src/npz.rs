//! A small, strict reader for NumPy `.npy` arrays and `.npz` archives (a zip of `.npy`
//! files, stored or deflated), for user-supplied head models.
//!
//! Supported: format versions 1.0–3.0, C order, little-endian `<f4 <f8 <i4 <i8 <u4 <u8`,
//! and the one-byte `|u1 |i1 |b1`. Everything else (Fortran order, big-endian, object or
//! string arrays, a data size that disagrees with the shape) is an error that names the
//! file and the key. Entries larger than [`MAX_ENTRY_BYTES`] are refused before they are
//! read, so a hostile archive cannot make us allocate without bound.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest `.npy` entry we read (FLAME's full `shapedirs` in f64 is about 50 MB).
pub const MAX_ENTRY_BYTES: u64 = 1 << 30;

/// Element type of an array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    F32,
    F64,
    I8,
    I32,
    I64,
    U8,
    U32,
    U64,
    Bool,
}

impl Dtype {
    fn parse(descr: &str) -> Option<Dtype> {
        Some(match descr {
            "<f4" => Dtype::F32,
            "<f8" => Dtype::F64,
            "|i1" | "<i1" => Dtype::I8,
            "<i4" => Dtype::I32,
            "<i8" => Dtype::I64,
            "|u1" | "<u1" => Dtype::U8,
            "<u4" => Dtype::U32,
            "<u8" => Dtype::U64,
            "|b1" => Dtype::Bool,
            _ => return None,
        })
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::I8 | Dtype::U8 | Dtype::Bool => 1,
            Dtype::F32 | Dtype::I32 | Dtype::U32 => 4,
            Dtype::F64 | Dtype::I64 | Dtype::U64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Dtype::F32 | Dtype::F64)
    }
}

/// One array: its shape and its little-endian element bytes in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    data: Vec<u8>,
}

impl NpyArray {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// True when the array has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Parses the bytes of one `.npy` file.
    pub fn parse(bytes: &[u8]) -> Result<NpyArray, String> {
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err("not a .npy array (bad magic)".into());
        }
        let (major, minor) = (bytes[6], bytes[7]);
        let (header_len, start): (usize, usize) = match major {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 => {
                if bytes.len() < 12 {
                    return Err("truncated .npy header".into());
                }
                (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
            }
            _ => return Err(format!(".npy format version {major}.{minor} is not supported (1.0–3.0 are)")),
        };
        let end = start.checked_add(header_len).filter(|&e| e <= bytes.len()).ok_or("truncated .npy header")?;
        let header = std::str::from_utf8(&bytes[start..end]).map_err(|_| "the .npy header is not text")?;
        let descr = dict_value(header, "descr").ok_or("the .npy header has no 'descr'")?;
        let descr = descr.trim().trim_matches(|c| c == '\'' || c == '"');
        let dtype = Dtype::parse(descr).ok_or_else(|| {
            format!(
                "dtype '{descr}' is not supported (little-endian f4, f8, i4, i8, u4, u8 and one-byte u1, i1, b1 are)"
            )
        })?;
        let fortran = dict_value(header, "fortran_order").ok_or("the .npy header has no 'fortran_order'")?;
        match fortran.trim() {
            "False" => {}
            "True" => return Err("Fortran-ordered arrays are not supported; save it C-ordered".into()),
            other => return Err(format!("bad 'fortran_order' value {other}")),
        }
        let shape_text = dict_value(header, "shape").ok_or("the .npy header has no 'shape'")?;
        let inner = shape_text
            .trim()
            .strip_prefix('(')
            .and_then(|s| s.strip_suffix(')'))
            .ok_or_else(|| format!("bad 'shape' {shape_text}"))?;
        let shape: Vec<usize> = inner
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().map_err(|_| format!("bad dimension '{s}' in 'shape'")))
            .collect::<Result<_, _>>()?;
        let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or("shape overflows")?;
        let nbytes = count.checked_mul(dtype.size()).ok_or("shape overflows")?;
        let data = &bytes[end..];
        if data.len() != nbytes {
            return Err(format!("shape {shape:?} of {descr} needs {nbytes} data bytes, the file has {}", data.len()));
        }
        Ok(NpyArray { dtype, shape, data: data.to_vec() })
    }

    fn element(&self, i: usize) -> f64 {
        let s = self.dtype.size();
        let b = &self.data[i * s..(i + 1) * s];
        match self.dtype {
            Dtype::F32 => f32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            Dtype::F64 => f64::from_le_bytes(b.try_into().unwrap_or_default()),
            Dtype::I8 => b[0] as i8 as f64,
            Dtype::U8 | Dtype::Bool => b[0] as f64,
            Dtype::I32 => i32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            Dtype::U32 => u32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            Dtype::I64 => i64::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            Dtype::U64 => u64::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
        }
    }

    /// Every element as f32 (C order).
    pub fn to_f32(&self) -> Vec<f32> {
        (0..self.len()).map(|i| self.element(i) as f32).collect()
    }

    /// Every element as a u32 index; `None` for floats, negative or too large values.
    pub fn to_u32(&self) -> Option<Vec<u32>> {
        if !self.dtype.is_integer() {
            return None;
        }
        (0..self.len())
            .map(|i| {
                let v = self.element(i);
                (v >= 0.0 && v <= u32::MAX as f64).then_some(v as u32)
            })
            .collect()
    }
}

/// The value text of `key` in a Python dict literal such as
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (5023, 3), }`.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'")).or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[at + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    // The value ends at the first comma outside parentheses and quotes.
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    for (i, ch) in rest.char_indices() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '\'' | '"') => quote = Some(ch),
            (None, '(') => depth += 1,
            (None, ')') => depth -= 1,
            (None, ',' | '}') if depth == 0 => return Some(&rest[..i]),
            _ => {}
        }
    }
    None
}

/// An opened `.npz` archive: its arrays by key (the entry name without `.npy`).
#[derive(Debug)]
pub struct Npz {
    pub path: PathBuf,
    arrays: BTreeMap<String, NpyArray>,
}

impl Npz {
    /// Reads every `.npy` entry of the archive at `path`.
    pub fn open(path: &Path) -> Result<Npz, crate::HeadError> {
        let err = |msg: String| crate::HeadError::Model { path: path.to_path_buf(), msg };
        let file = std::fs::File::open(path).map_err(|e| crate::HeadError::io(path, e))?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| err(format!("not an .npz (zip) archive: {e}")))?;
        let mut arrays = BTreeMap::new();
        for i in 0..zip.len() {
            let mut entry = zip.by_index(i).map_err(|e| err(format!("zip entry {i}: {e}")))?;
            let name = entry.name().to_string();
            let Some(key) = name.strip_suffix(".npy") else { continue };
            if entry.size() > MAX_ENTRY_BYTES {
                return Err(err(format!(
                    "key '{key}': {} bytes, more than the {MAX_ENTRY_BYTES} we read",
                    entry.size()
                )));
            }
            let mut bytes = Vec::with_capacity(entry.size() as usize);
            // `take` guards against an entry that inflates past its declared size.
            (&mut entry)
                .take(MAX_ENTRY_BYTES + 1)
                .read_to_end(&mut bytes)
                .map_err(|e| err(format!("key '{key}': {e}")))?;
            if bytes.len() as u64 > MAX_ENTRY_BYTES {
                return Err(err(format!("key '{key}': more than {MAX_ENTRY_BYTES} bytes")));
            }
            let array = NpyArray::parse(&bytes).map_err(|m| err(format!("key '{key}': {m}")))?;
            arrays.insert(key.to_string(), array);
        }
        Ok(Npz { path: path.to_path_buf(), arrays })
    }

    /// The keys, sorted.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.arrays.keys().map(String::as_str)
    }

    /// The array under `key`, if present.
    pub fn get(&self, key: &str) -> Option<&NpyArray> {
        self.arrays.get(key)
    }

    fn err(&self, key: &str, msg: impl std::fmt::Display) -> crate::HeadError {
        crate::HeadError::Model { path: self.path.clone(), msg: format!("key '{key}': {msg}") }
    }

    /// The first of `keys` present, or an error listing what the archive has.
    pub fn require<'k>(&self, keys: &[&'k str]) -> Result<(&'k str, &NpyArray), crate::HeadError> {
        for k in keys {
            if let Some(a) = self.arrays.get(*k) {
                return Ok((k, a));
            }
        }
        Err(crate::HeadError::Model {
            path: self.path.clone(),
            msg: format!(
                "no '{}' array (the archive has: {})",
                keys.join("' or '"),
                self.keys().collect::<Vec<_>>().join(", ")
            ),
        })
    }

    /// `key` as rows of `width` finite floats (shape (n, width)).
    pub fn rows_f32<const W: usize>(&self, key: &str, a: &NpyArray) -> Result<Vec<[f32; W]>, crate::HeadError> {
        if a.shape.len() != 2 || a.shape[1] != W {
            return Err(self.err(key, format!("shape {:?}, expected (n, {W})", a.shape)));
        }
        let v = a.to_f32();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(self.err(key, format!("non-finite value at row {}", i / W)));
        }
        Ok(v.chunks_exact(W).map(|c| std::array::from_fn(|k| c[k])).collect())
    }

    /// `key` as rows of `W` indices (shape (n, W), an integer dtype).
    pub fn rows_u32<const W: usize>(&self, key: &str, a: &NpyArray) -> Result<Vec<[u32; W]>, crate::HeadError> {
        if a.shape.len() != 2 || a.shape[1] != W {
            return Err(self.err(key, format!("shape {:?}, expected (n, {W})", a.shape)));
        }
        let v =
            a.to_u32().ok_or_else(|| self.err(key, format!("{:?} values must be non-negative integers", a.dtype)))?;
        Ok(v.chunks_exact(W).map(|c| std::array::from_fn(|k| c[k])).collect())
    }
}

/// Writes arrays as an uncompressed `.npz`, for tests and tools (the inverse of [`Npz::open`]).
/// `arrays`: key, dtype descr (e.g. `"<f4"`), shape, little-endian element bytes.
pub fn write_npz(path: &Path, arrays: &[(&str, &str, Vec<usize>, Vec<u8>)]) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (key, descr, shape, data) in arrays {
        zip.start_file(format!("{key}.npy"), opts).map_err(std::io::Error::other)?;
        let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
        let shape_text = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
        let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
        // Pad with spaces so magic + header ends on a 64-byte boundary, then a newline.
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        std::io::Write::write_all(&mut zip, &out)?;
    }
    zip.finish().map_err(std::io::Error::other)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, data: &[u8], fortran: &str) -> Vec<u8> {
        let header = format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}\n");
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn parses_supported_dtypes_and_shapes() {
        let f: Vec<u8> = [1.5f32, -2.0, 3.25, 4.0, 5.0, 6.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        let a = NpyArray::parse(&npy("<f4", "(2, 3)", &f, "False")).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.to_f32(), vec![1.5, -2.0, 3.25, 4.0, 5.0, 6.0]);
        assert_eq!(a.to_u32(), None, "floats are not indices");
        let d: Vec<u8> = [7i64, 9].iter().flat_map(|x| x.to_le_bytes()).collect();
        let a = NpyArray::parse(&npy("<i8", "(2,)", &d, "False")).unwrap();
        assert_eq!(a.to_u32(), Some(vec![7, 9]));
        let a = NpyArray::parse(&npy("|b1", "(3,)", &[1, 0, 1], "False")).unwrap();
        assert_eq!(a.to_u32(), Some(vec![1, 0, 1]));
        let neg: Vec<u8> = [-1i32].iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(NpyArray::parse(&npy("<i4", "(1,)", &neg, "False")).unwrap().to_u32(), None);
        // A scalar has shape () and one element.
        let a = NpyArray::parse(&npy("<f8", "()", &2.5f64.to_le_bytes(), "False")).unwrap();
        assert_eq!(a.to_f32(), vec![2.5]);
    }

    #[test]
    fn rejects_what_it_cannot_read() {
        let f = [0u8; 8];
        for (bytes, want) in [
            (npy(">f4", "(2,)", &f, "False"), "dtype '>f4'"),
            (npy("<f4", "(2,)", &f, "True"), "Fortran"),
            (npy("<f4", "(3,)", &f, "False"), "needs 12 data bytes"),
            (npy("<f4", "(a,)", &f, "False"), "bad dimension"),
            (npy("O", "(1,)", &f, "False"), "not supported"),
            (npy("<f4", "(99999999999, 99999999999, 9999999999)", &f, "False"), "overflows"),
            (b"PK\x03\x04junk".to_vec(), "bad magic"),
            (b"\x93NUMPY\x01\x00\xff\x00{".to_vec(), "truncated"),
        ] {
            let e = NpyArray::parse(&bytes).unwrap_err();
            assert!(e.contains(want), "{e} should mention {want}");
        }
    }

    #[test]
    fn npz_round_trip_and_errors_name_file_and_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npz");
        let v: Vec<u8> = [0.0f64, 1.0, 2.0, 3.0, 4.0, 5.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        let f: Vec<u8> = [0u32, 1, 2].iter().flat_map(|x| x.to_le_bytes()).collect();
        write_npz(&path, &[("v", "<f8", vec![2, 3], v), ("f", "<u4", vec![1, 3], f)]).unwrap();
        let z = Npz::open(&path).unwrap();
        assert_eq!(z.keys().collect::<Vec<_>>(), vec!["f", "v"]);
        let (k, a) = z.require(&["v_template", "v"]).unwrap();
        assert_eq!(z.rows_f32::<3>(k, a).unwrap(), vec![[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]);
        let (k, a) = z.require(&["f"]).unwrap();
        assert_eq!(z.rows_u32::<3>(k, a).unwrap(), vec![[0, 1, 2]]);
        let e = z.rows_f32::<2>("v", z.get("v").unwrap()).unwrap_err().to_string();
        assert!(e.contains("m.npz") && e.contains("'v'") && e.contains("(n, 2)"), "{e}");
        let e = z.require(&["shapedirs"]).unwrap_err().to_string();
        assert!(e.contains("m.npz") && e.contains("shapedirs") && e.contains("f, v"), "{e}");
        // Not a zip.
        let junk = dir.path().join("junk.npz");
        std::fs::write(&junk, b"hello").unwrap();
        let e = Npz::open(&junk).unwrap_err().to_string();
        assert!(e.contains("junk.npz") && e.contains("zip"), "{e}");
    }
}
