//! The Alembic object/property layer on top of the Ogawa container ([`crate::ogawa`]): an
//! archive is a tree of objects, each with a compound of typed properties. This module
//! turns such a tree into bytes and back; what the objects *mean* (curves, groom
//! attributes) is [`crate::alembic`]'s business.
//!
//! Archive layout (the root Ogawa group's children, as Alembic's Ogawa back end lays them):
//! 0 file version (i32 0), 1 library version (i32), 2 the top object, 3 archive metadata
//! (string), 4 time samplings, 5 indexed metadata. An object group is
//! `[properties compound, child objects..., child headers data]`; the headers data ends in
//! 32 bytes of hashes. A compound group is `[child properties..., property headers data]`.
//! An array property's group holds `[sample data, dimensions]` pairs, a scalar's one sample
//! data per sample; every non-empty sample starts with a 16-byte key (a 128-bit hash of the
//! bytes, which readers use only to share identical samples).
//!
//! Only what a static groom needs is written: one sample per property, identity time
//! sampling, metadata stored inline. The reader takes any number of samples and returns the
//! first, and also understands indexed metadata, so files written by Alembic itself read too.

use crate::ogawa::{self, Child, Node};
use crate::IoError;

/// Alembic's plain-old-data types, numbered as in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pod {
    Bool,
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F16,
    F32,
    F64,
    Str,
    WStr,
}

impl Pod {
    const ALL: [Pod; 14] = [
        Pod::Bool,
        Pod::U8,
        Pod::I8,
        Pod::U16,
        Pod::I16,
        Pod::U32,
        Pod::I32,
        Pod::U64,
        Pod::I64,
        Pod::F16,
        Pod::F32,
        Pod::F64,
        Pod::Str,
        Pod::WStr,
    ];

    fn code(self) -> u32 {
        Pod::ALL.iter().position(|&p| p == self).expect("listed") as u32
    }

    /// Bytes of one value (strings: 0, they are NUL-terminated).
    pub(crate) fn size(self) -> usize {
        match self {
            Pod::Bool | Pod::U8 | Pod::I8 => 1,
            Pod::U16 | Pod::I16 | Pod::F16 => 2,
            Pod::U32 | Pod::I32 | Pod::F32 | Pod::WStr => 4,
            Pod::U64 | Pod::I64 | Pod::F64 => 8,
            Pod::Str => 0,
        }
    }

    /// The name Alembic puts in a geometry parameter's `podName` metadata.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Pod::Bool => "bool_t",
            Pod::U8 => "uint8_t",
            Pod::I8 => "int8_t",
            Pod::U16 => "uint16_t",
            Pod::I16 => "int16_t",
            Pod::U32 => "uint32_t",
            Pod::I32 => "int32_t",
            Pod::U64 => "uint64_t",
            Pod::I64 => "int64_t",
            Pod::F16 => "float16_t",
            Pod::F32 => "float32_t",
            Pod::F64 => "float64_t",
            Pod::Str => "string",
            Pod::WStr => "wstring",
        }
    }
}

/// A property's value: a compound of properties, or the first sample of a typed one.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Value {
    Compound(Vec<Property>),
    /// One value of `extent` PODs; `bytes` are little-endian (strings: NUL-terminated).
    Scalar {
        pod: Pod,
        extent: u8,
        bytes: Vec<u8>,
    },
    /// `len` elements of `extent` PODs each.
    Array {
        pod: Pod,
        extent: u8,
        len: usize,
        bytes: Vec<u8>,
    },
}

/// A named property with its metadata (`key=value;key=value`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Property {
    pub name: String,
    pub meta: String,
    pub value: Value,
}

/// An object: name, metadata, properties and children.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Object {
    pub name: String,
    pub meta: String,
    pub props: Vec<Property>,
    pub children: Vec<Object>,
}

/// The value of `key` in Alembic metadata (`key=value;...`).
pub(crate) fn meta_get<'m>(meta: &'m str, key: &str) -> Option<&'m str> {
    meta.split(';').find_map(|kv| kv.split_once('=').filter(|(k, _)| *k == key).map(|(_, v)| v))
}

/// The library version written (1.8.12, the Alembic release whose layout this follows).
const LIBRARY_VERSION: i32 = 10812;

/// Encodes an archive whose top object is `top` (its name and metadata are not stored;
/// `archive_meta` is the archive's metadata).
pub(crate) fn encode_archive(top: &Object, archive_meta: &str) -> Vec<u8> {
    // Time sampling 0, the identity: max samples 1, 1 s per cycle, one stored time 0.
    let mut ts = Vec::new();
    ts.extend_from_slice(&1u32.to_le_bytes());
    ts.extend_from_slice(&1f64.to_le_bytes());
    ts.extend_from_slice(&1u32.to_le_bytes());
    ts.extend_from_slice(&0f64.to_le_bytes());
    ogawa::encode(&[
        Node::Data(0i32.to_le_bytes().to_vec()),
        Node::Data(LIBRARY_VERSION.to_le_bytes().to_vec()),
        object_node(top),
        Node::Data(archive_meta.as_bytes().to_vec()),
        Node::Data(ts),
        Node::Data(Vec::new()),
    ])
}

fn object_node(obj: &Object) -> Node {
    let mut kids = vec![compound_node(&obj.props)];
    let mut headers = Vec::new();
    for c in &obj.children {
        kids.push(object_node(c));
        push_u32(&mut headers, c.name.len() as u32, 2);
        headers.extend_from_slice(c.name.as_bytes());
        if c.meta.is_empty() {
            headers.push(0);
        } else {
            headers.push(0xff);
            push_u32(&mut headers, c.meta.len() as u32, 2);
            headers.extend_from_slice(c.meta.as_bytes());
        }
    }
    // Hashes of the properties and of the children; readers only compare them.
    headers.extend_from_slice(&props_digest(&obj.props));
    let child_digests: Vec<u8> = obj.children.iter().flat_map(object_digest).collect();
    headers.extend_from_slice(&murmur3_128(&child_digests, 0));
    kids.push(Node::Data(headers));
    Node::Group(kids)
}

/// A 16-byte digest of properties: names, metadata and values.
fn props_digest(props: &[Property]) -> [u8; 16] {
    let mut all = Vec::new();
    for p in props {
        all.extend_from_slice(p.name.as_bytes());
        all.push(0);
        all.extend_from_slice(p.meta.as_bytes());
        all.push(0);
        match &p.value {
            Value::Compound(c) => all.extend_from_slice(&props_digest(c)),
            Value::Scalar { bytes, .. } | Value::Array { bytes, .. } => all.extend_from_slice(&murmur3_128(bytes, 0)),
        }
    }
    murmur3_128(&all, 0)
}

fn object_digest(o: &Object) -> [u8; 16] {
    let mut all = o.name.as_bytes().to_vec();
    all.push(0);
    all.extend_from_slice(o.meta.as_bytes());
    all.extend_from_slice(&props_digest(&o.props));
    all.extend(o.children.iter().flat_map(object_digest));
    murmur3_128(&all, 0)
}

fn compound_node(props: &[Property]) -> Node {
    if props.is_empty() {
        return Node::Group(Vec::new());
    }
    let mut kids = Vec::with_capacity(props.len() + 1);
    let mut headers = Vec::new();
    for p in props {
        kids.push(property_node(&p.value));
        write_property_header(&mut headers, p);
    }
    kids.push(Node::Data(headers));
    Node::Group(kids)
}

fn sample_data(pod: Pod, bytes: &[u8]) -> Node {
    if bytes.is_empty() {
        return Node::Data(Vec::new());
    }
    let mut d = murmur3_128(bytes, pod.size().max(1) as u64).to_vec();
    d.extend_from_slice(bytes);
    Node::Data(d)
}

fn property_node(v: &Value) -> Node {
    match v {
        Value::Compound(props) => compound_node(props),
        Value::Scalar { pod, bytes, .. } => Node::Group(vec![sample_data(*pod, bytes)]),
        Value::Array { pod, len, bytes, .. } => {
            // Rank-1 dimensions are implied by the data size, except for strings.
            let dims =
                if matches!(pod, Pod::Str | Pod::WStr) { (*len as u64).to_le_bytes().to_vec() } else { Vec::new() };
            Node::Group(vec![sample_data(*pod, bytes), Node::Data(dims)])
        }
    }
}

fn push_u32(out: &mut Vec<u8>, v: u32, hint: u32) {
    match hint {
        0 => out.push(v as u8),
        1 => out.extend_from_slice(&(v as u16).to_le_bytes()),
        _ => out.extend_from_slice(&v.to_le_bytes()),
    }
}

/// One property header, bit for bit as Alembic's Ogawa back end packs it: an info word
/// (type, size hint, POD, flags, extent, metadata index), then the sample count, the name
/// and the inline metadata, their sizes in the width the size hint says.
fn write_property_header(out: &mut Vec<u8>, p: &Property) {
    let compound = matches!(p.value, Value::Compound(_));
    let num_samples = u32::from(!compound);
    let max = (p.meta.len() as u32).max(p.name.len() as u32).max(num_samples);
    let hint = if max > 255 && max < 65536 {
        1
    } else if max >= 65536 {
        2
    } else {
        0
    };
    let md_index: u32 = if p.meta.is_empty() { 0 } else { 0xff };
    let mut info = (hint << 2) | (md_index << 20);
    let (ptype, pod, extent) = match &p.value {
        Value::Compound(_) => (0, Pod::Bool, 0),
        Value::Scalar { pod, extent, .. } => (1, *pod, *extent),
        Value::Array { pod, extent, len, .. } => (2 | u32::from(*len == 1), *pod, *extent),
    };
    if !compound {
        // Type, POD, "all samples equal" (first = last changed index = 0), homogeneous.
        info |= ptype | (pod.code() << 4) | 0x800 | 0x400 | (u32::from(extent) << 12);
    }
    push_u32(out, info, 2);
    if !compound {
        push_u32(out, num_samples, hint);
    }
    push_u32(out, p.name.len() as u32, hint);
    out.extend_from_slice(p.name.as_bytes());
    if md_index == 0xff {
        push_u32(out, p.meta.len() as u32, hint);
        out.extend_from_slice(p.meta.as_bytes());
    }
}

/// MurmurHash3, x64 128-bit variant (Austin Appleby's public-domain algorithm).
fn murmur3_128(data: &[u8], seed: u64) -> [u8; 16] {
    const C1: u64 = 0x87c3_7b91_1142_53d5;
    const C2: u64 = 0x4cf5_ad43_2745_937f;
    let (mut h1, mut h2) = (seed, seed);
    let mut chunks = data.chunks_exact(16);
    for b in &mut chunks {
        let k1 = u64::from_le_bytes(b[..8].try_into().expect("8"));
        let k2 = u64::from_le_bytes(b[8..].try_into().expect("8"));
        h1 ^= k1.wrapping_mul(C1).rotate_left(31).wrapping_mul(C2);
        h1 = h1.rotate_left(27).wrapping_add(h2).wrapping_mul(5).wrapping_add(0x52dc_e729);
        h2 ^= k2.wrapping_mul(C2).rotate_left(33).wrapping_mul(C1);
        h2 = h2.rotate_left(31).wrapping_add(h1).wrapping_mul(5).wrapping_add(0x3849_5ab5);
    }
    let tail = chunks.remainder();
    let mut t = [0u8; 16];
    t[..tail.len()].copy_from_slice(tail);
    if tail.len() > 8 {
        h2 ^= u64::from_le_bytes(t[8..].try_into().expect("8")).wrapping_mul(C2).rotate_left(33).wrapping_mul(C1);
    }
    if !tail.is_empty() {
        h1 ^= u64::from_le_bytes(t[..8].try_into().expect("8")).wrapping_mul(C1).rotate_left(31).wrapping_mul(C2);
    }
    let fmix = |mut k: u64| {
        k ^= k >> 33;
        k = k.wrapping_mul(0xff51_afd7_ed55_8ccd);
        k ^= k >> 33;
        k = k.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        k ^ (k >> 33)
    };
    h1 ^= data.len() as u64;
    h2 ^= data.len() as u64;
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    h1 = fmix(h1);
    h2 = fmix(h2);
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    let mut out = [0u8; 16];
    out[..8].copy_from_slice(&h1.to_le_bytes());
    out[8..].copy_from_slice(&h2.to_le_bytes());
    out
}

/// Objects and compounds nest at most this deep in files we read (Alembic scenes rarely
/// pass 20; the limit keeps malformed, self-referencing files from recursing forever).
const MAX_DEPTH: usize = 64;

/// Decodes an archive: its top object (named "ABC") and the archive metadata.
pub(crate) fn parse_archive(bytes: &[u8], name: &str) -> Result<(Object, String), IoError> {
    let (r, root) = ogawa::Reader::new(bytes, name)?;
    let kids = r.group(root)?;
    let data_at = |i: usize| match kids.get(i) {
        Some(Child::Data(d)) => r.data(*d),
        _ => Err(r.err(root, format!("archive root child {i} is missing or not data"))),
    };
    let version = data_at(0)?;
    if version.len() != 4 || i32::from_le_bytes(version.try_into().expect("4")) != 0 {
        return Err(r.err(root, "unsupported Alembic Ogawa file version (expected 0)"));
    }
    let archive_meta = String::from_utf8_lossy(data_at(3)?).into_owned();
    let indexed = parse_indexed_meta(data_at(5).unwrap_or(&[]));
    let Some(Child::Group(top)) = kids.get(2) else {
        return Err(r.err(root, "archive root child 2 (the top object) is not a group"));
    };
    // Ogawa lets groups share children, so a crafted file could make a tree walk exponential
    // or copy one block many times: every group visited costs 8 and every byte copied 1
    // from a budget proportional to the file's size.
    let budget = std::cell::Cell::new(4 * bytes.len() as u64 + (1 << 20));
    let ctx = Ctx { r: &r, indexed, budget };
    let mut obj = ctx.object(*top, 0)?;
    obj.name = "ABC".into();
    Ok((obj, archive_meta))
}

fn parse_indexed_meta(d: &[u8]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < d.len() {
        let n = d[i] as usize;
        let s = d.get(i + 1..i + 1 + n).unwrap_or(&d[i + 1..]);
        out.push(String::from_utf8_lossy(s).into_owned());
        i += 1 + n;
    }
    out
}

struct Ctx<'a, 'b> {
    r: &'b ogawa::Reader<'a>,
    indexed: Vec<String>,
    budget: std::cell::Cell<u64>,
}

/// A cursor over a headers data block.
struct Cur<'a> {
    d: &'a [u8],
    at: usize,
    pos: u64,
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: usize, r: &ogawa::Reader) -> Result<&'a [u8], IoError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.d.len());
        let end = end.ok_or_else(|| r.err(self.pos, format!("header data ends early at byte {} of it", self.at)))?;
        let s = &self.d[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self, hint: u32, r: &ogawa::Reader) -> Result<u32, IoError> {
        Ok(match hint {
            0 => u32::from(self.take(1, r)?[0]),
            1 => u32::from(u16::from_le_bytes(self.take(2, r)?.try_into().expect("2"))),
            _ => u32::from_le_bytes(self.take(4, r)?.try_into().expect("4")),
        })
    }

    fn string(&mut self, n: u32, r: &ogawa::Reader) -> Result<String, IoError> {
        Ok(String::from_utf8_lossy(self.take(n as usize, r)?).into_owned())
    }
}

impl Ctx<'_, '_> {
    fn spend(&self, cost: u64, at: u64) -> Result<(), IoError> {
        let left = self.budget.get().checked_sub(cost + 8);
        self.budget.set(left.ok_or_else(|| self.r.err(at, "the file refers to the same data too many times"))?);
        Ok(())
    }

    fn meta(&self, index: u32, cur: &mut Cur, hint: u32) -> Result<String, IoError> {
        match index {
            0 => Ok(String::new()),
            0xff => {
                let n = cur.u32(hint, self.r)?;
                cur.string(n, self.r)
            }
            i => self
                .indexed
                .get(i as usize - 1)
                .cloned()
                .ok_or_else(|| self.r.err(cur.pos, format!("metadata index {i} is not in the archive's table"))),
        }
    }

    fn object(&self, pos: u64, depth: usize) -> Result<Object, IoError> {
        if depth > MAX_DEPTH {
            return Err(self.r.err(pos, format!("objects nest deeper than {MAX_DEPTH}")));
        }
        self.spend(0, pos)?;
        let kids = self.r.group(pos)?;
        let mut obj = Object::default();
        if let Some(Child::Group(p)) = kids.first() {
            obj.props = self.compound(*p, depth + 1)?;
        }
        let Some(&Child::Data(h)) = kids.last().filter(|_| kids.len() >= 2) else {
            return Ok(obj);
        };
        let d = self.r.data(h)?;
        let body =
            d.len().checked_sub(32).ok_or_else(|| self.r.err(pos, "object headers shorter than their hashes"))?;
        let mut cur = Cur { d: &d[..body], at: 0, pos: h.unwrap_or(pos) };
        let mut i = 1;
        while cur.at < body {
            let n = cur.u32(2, self.r)?;
            let name = cur.string(n, self.r)?;
            let idx = cur.u32(0, self.r)?;
            let meta = self.meta(idx, &mut cur, 2)?;
            let Some(&Child::Group(g)) = kids.get(i).filter(|_| i < kids.len() - 1) else {
                return Err(self.r.err(pos, format!("object header {name:?} has no object group")));
            };
            let mut child = self.object(g, depth + 1)?;
            child.name = name;
            child.meta = meta;
            obj.children.push(child);
            i += 1;
        }
        Ok(obj)
    }

    fn compound(&self, pos: u64, depth: usize) -> Result<Vec<Property>, IoError> {
        if depth > MAX_DEPTH {
            return Err(self.r.err(pos, format!("properties nest deeper than {MAX_DEPTH}")));
        }
        self.spend(0, pos)?;
        let kids = self.r.group(pos)?;
        let Some(&Child::Data(h)) = kids.last() else { return Ok(Vec::new()) };
        let d = self.r.data(h)?;
        let mut cur = Cur { d, at: 0, pos: h.unwrap_or(pos) };
        let mut props = Vec::new();
        while cur.at < d.len() {
            let info = cur.u32(2, self.r)?;
            let hint = (info >> 2) & 3;
            let ptype = info & 3;
            let pod_code = (info >> 4) & 0xf;
            let extent = ((info >> 12) & 0xff) as u8;
            if ptype != 0 {
                // Sample count, first/last changed index, time sampling: only the first
                // sample is read, so these are skipped.
                let skip = 1 + 2 * usize::from(info & 0x200 != 0) + usize::from(info & 0x100 != 0);
                for _ in 0..skip {
                    cur.u32(hint, self.r)?;
                }
            }
            let n = cur.u32(hint, self.r)?;
            let name = cur.string(n, self.r)?;
            let meta = self.meta((info >> 20) & 0xff, &mut cur, hint)?;
            let Some(&child) = kids.get(props.len()).filter(|_| props.len() < kids.len() - 1) else {
                return Err(self.r.err(pos, format!("property header {name:?} has no property group")));
            };
            let Child::Group(g) = child else {
                return Err(self.r.err(pos, format!("property {name:?} is stored as data, not a group")));
            };
            let value = if ptype == 0 {
                Value::Compound(self.compound(g, depth + 1)?)
            } else {
                let pod = *Pod::ALL.get(pod_code as usize).ok_or_else(|| {
                    IoError::unsupported(self.r.name(), crate::Location::Byte(g), format!("POD type {pod_code}"))
                })?;
                self.first_sample(g, ptype == 1, pod, extent)?
            };
            props.push(Property { name, meta, value });
        }
        Ok(props)
    }

    /// The first sample of a scalar or array property stored at group `g`.
    fn first_sample(&self, g: u64, scalar: bool, pod: Pod, extent: u8) -> Result<Value, IoError> {
        self.spend(0, g)?;
        let kids = self.r.group(g)?;
        let raw = match kids.first() {
            Some(Child::Data(d)) => self.r.data(*d)?,
            None => &[],
            Some(Child::Group(_)) => return Err(self.r.err(g, "property sample is a group, not data")),
        };
        self.spend(raw.len() as u64, g)?;
        let bytes = if raw.is_empty() {
            Vec::new()
        } else if raw.len() < 16 {
            return Err(self.r.err(g, "property sample shorter than its 16-byte key"));
        } else {
            raw[16..].to_vec()
        };
        if scalar {
            return Ok(Value::Scalar { pod, extent, bytes });
        }
        let ext = usize::from(extent.max(1));
        let len = match pod {
            Pod::Str => bytes.iter().filter(|&&b| b == 0).count(),
            _ => bytes.len() / (pod.size() * ext) * ext,
        };
        if pod != Pod::Str && len * pod.size() != bytes.len() {
            return Err(self
                .r
                .err(g, format!("array sample of {} bytes is not a whole number of values", bytes.len())));
        }
        Ok(Value::Array { pod, extent, len: len / if pod == Pod::Str { 1 } else { ext }, bytes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f32s(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn objects_and_properties_round_trip() {
        let leaf = Object {
            name: "curves".into(),
            meta: "schema=AbcGeom_Curve_v2".into(),
            props: vec![Property {
                name: ".geom".into(),
                meta: "schema=AbcGeom_Curve_v2".into(),
                value: Value::Compound(vec![
                    Property {
                        name: "P".into(),
                        meta: "interpretation=point".into(),
                        value: Value::Array {
                            pod: Pod::F32,
                            extent: 3,
                            len: 2,
                            bytes: f32s(&[1., 2., 3., 4., 5., 6.]),
                        },
                    },
                    Property {
                        name: "t".into(),
                        meta: String::new(),
                        value: Value::Scalar { pod: Pod::U8, extent: 4, bytes: vec![1, 0, 0, 0] },
                    },
                    Property {
                        name: "s".into(),
                        meta: "x".repeat(300),
                        value: Value::Array { pod: Pod::Str, extent: 1, len: 2, bytes: b"ab\0c\0".to_vec() },
                    },
                    Property {
                        name: "empty".into(),
                        meta: String::new(),
                        value: Value::Array { pod: Pod::I32, extent: 1, len: 0, bytes: vec![] },
                    },
                ]),
            }],
            children: vec![],
        };
        let top = Object { name: "ABC".into(), meta: String::new(), props: vec![], children: vec![leaf] };
        let bytes = encode_archive(&top, "_ai_Application=test");
        let (back, meta) = parse_archive(&bytes, "t.abc").unwrap();
        assert_eq!(meta, "_ai_Application=test");
        assert_eq!(back, top);
    }

    #[test]
    fn murmur3_matches_published_values() {
        // Reference values of MurmurHash3_x64_128 (seed 0): the empty input hashes to zero,
        // and "hello" is the widely published 0xcbd8a7b341bd9b02 5b1e906a48ae1d19.
        assert_eq!(murmur3_128(b"", 0), [0u8; 16]);
        let h = murmur3_128(b"hello", 0);
        assert_eq!(u64::from_le_bytes(h[..8].try_into().unwrap()), 0xcbd8_a7b3_41bd_9b02);
        assert_eq!(u64::from_le_bytes(h[8..].try_into().unwrap()), 0x5b1e_906a_48ae_1d19);
    }

    #[test]
    fn meta_get_finds_keys() {
        assert_eq!(meta_get("a=1;geoScope=uni;b=", "geoScope"), Some("uni"));
        assert_eq!(meta_get("a=1", "b"), None);
    }
}
