//! PLY (Stanford polygon format): strands as vertices + edges, meshes as vertices + faces.
//!
//! **Written**: `binary_little_endian 1.0`.
//! - Strands: `element vertex` (`float x y z`), `element edge` (`int vertex1 vertex2`, one
//!   per segment, in strand order), then a custom `element strand` with `uint count` (points
//!   per strand, empty strands included) and, when the groom has them, `float red green
//!   blue` (linear RGB), `float width` (metres) and `float root_u root_v`. Readers that do
//!   not know `strand` skip it; ours uses it to restore empty strands and attributes.
//! - Meshes: `element vertex` (`float x y z`, optional `float nx ny nz`, optional
//!   `uchar red green blue` as 8-bit sRGB, optional extra `float` attributes) and
//!   `element face` (`list uchar int vertex_indices`).
//!
//! **Read**: headers are parsed line by line (LF or CRLF, `comment`/`obj_info` lines,
//! any order of properties, every scalar type `char/int8 … double/float64`, list
//! properties with any count and index type); bodies may be `binary_little_endian` or
//! `ascii`. Unknown elements and properties are skipped. Faces (`vertex_indices` or
//! `vertex_index`) with more than three corners are fan-triangulated. Without a `strand`
//! element, strands are rebuilt from edges in file order: an edge whose first vertex is the
//! previous edge's second vertex continues the strand, any other edge starts a new one.
//!
//! **Not supported** (clear error): `binary_big_endian` bodies, files with neither edges
//! nor a `strand` element when strands are asked for.
//!
//! Every count is checked against the bytes that remain before anything is allocated.

use crate::error::Location;
use crate::groom::{Groom, StrandColors};
use crate::mesh_data::{validate, MeshData, MeshExtras};
use crate::{ColorSpace, IoError};
use glam::Vec3;
use strandhead_geom::{StrandSet, TriMesh};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    fn decode_le(self, b: &[u8]) -> f64 {
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(b[..8].try_into().unwrap()),
        }
    }
}

#[derive(Clone, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct ElementDecl {
    name: String,
    count: u64,
    props: Vec<Property>,
    line: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Body {
    Ascii,
    BinaryLe,
}

struct Header {
    body: Body,
    elements: Vec<ElementDecl>,
    body_start: usize,
}

/// Values of one element that we keep: every scalar property as a column, every list
/// property as per-row lengths plus a flat value buffer.
struct ElementData {
    count: usize,
    scalars: Vec<(String, Scalar, Vec<f64>)>,
    lists: Vec<(String, Vec<u32>, Vec<f64>)>,
    /// Where the element's data starts (byte for binary, line for ascii), for messages.
    start: Location,
}

impl ElementData {
    fn scalar(&self, name: &str) -> Option<&[f64]> {
        self.scalars.iter().find(|(n, _, _)| n == name).map(|(_, _, v)| v.as_slice())
    }

    fn scalar_type(&self, name: &str) -> Option<Scalar> {
        self.scalars.iter().find(|(n, _, _)| n == name).map(|(_, t, _)| *t)
    }
}

fn parse_header(bytes: &[u8], file: &str) -> Result<Header, IoError> {
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut body = None;
    let mut elements: Vec<ElementDecl> = Vec::new();
    loop {
        line_no += 1;
        let rest = &bytes[pos..];
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            return Err(IoError::format(file, Location::Line(line_no), "header ends without an end_header line"));
        };
        let raw = &rest[..nl];
        pos += nl + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = std::str::from_utf8(raw)
            .map_err(|_| IoError::format(file, Location::Line(line_no), "header line is not text"))?;
        let mut words = line.split_ascii_whitespace();
        let first = words.next();
        if line_no == 1 {
            if first != Some("ply") || words.next().is_some() {
                return Err(IoError::format(file, Location::Line(1), "not a PLY file (first line must be \"ply\")"));
            }
            continue;
        }
        let err = |m: String| IoError::format(file, Location::Line(line_no), m);
        match first {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                let kind = words.next().unwrap_or("");
                body = Some(match kind {
                    "ascii" => Body::Ascii,
                    "binary_little_endian" => Body::BinaryLe,
                    "binary_big_endian" => {
                        return Err(IoError::unsupported(
                            file,
                            Location::Line(line_no),
                            "binary_big_endian PLY bodies (convert to binary_little_endian or ascii)",
                        ))
                    }
                    other => return Err(err(format!("unknown format {other:?}"))),
                });
                match words.next() {
                    Some("1.0") | Some("1") => {}
                    v => return Err(err(format!("unknown PLY version {v:?}"))),
                }
            }
            Some("element") => {
                let (Some(name), Some(count)) = (words.next(), words.next()) else {
                    return Err(err("element line needs a name and a count".into()));
                };
                let count: u64 = count.parse().map_err(|_| err(format!("element {name}: bad count {count:?}")))?;
                elements.push(ElementDecl { name: name.to_string(), count, props: Vec::new(), line: line_no });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(err("property before any element".into()));
                };
                let ty = words.next().unwrap_or("");
                let kind = if ty == "list" {
                    let (c, i) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
                    let count = Scalar::parse(c).ok_or_else(|| err(format!("unknown list count type {c:?}")))?;
                    let item = Scalar::parse(i).ok_or_else(|| err(format!("unknown list item type {i:?}")))?;
                    if !count.is_integer() {
                        return Err(err(format!("list count type {c} is not an integer type")));
                    }
                    Kind::List { count, item }
                } else {
                    Kind::Scalar(Scalar::parse(ty).ok_or_else(|| err(format!("unknown property type {ty:?}")))?)
                };
                let name = words.next().ok_or_else(|| err("property without a name".into()))?;
                el.props.push(Property { name: name.to_string(), kind });
            }
            Some("end_header") => break,
            Some(other) => return Err(err(format!("unknown header keyword {other:?}"))),
        }
    }
    let body = body.ok_or_else(|| IoError::format(file, Location::Line(2), "header has no format line"))?;
    Ok(Header { body, elements, body_start: pos })
}

/// Reads values from the body, binary or ascii, with positions for messages.
struct BodyReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    body: Body,
    line: usize,
    file: &'a str,
}

impl<'a> BodyReader<'a> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    fn here(&self) -> Location {
        match self.body {
            Body::BinaryLe => Location::Byte(self.pos as u64),
            Body::Ascii => Location::Line(self.line),
        }
    }

    fn next_token(&mut self) -> Option<&'a str> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            if self.bytes[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return None;
        }
        // A non-text token still comes back, so the caller reports it as a bad value.
        Some(std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("<not text>"))
    }

    fn read(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<f64, IoError> {
        match self.body {
            Body::BinaryLe => {
                let n = ty.size();
                if self.remaining() < n {
                    return Err(IoError::format(self.file, self.here(), format!("file ends inside {}", what())));
                }
                let v = ty.decode_le(&self.bytes[self.pos..self.pos + n]);
                self.pos += n;
                Ok(v)
            }
            Body::Ascii => {
                let loc = self.here();
                let Some(tok) = self.next_token() else {
                    return Err(IoError::format(self.file, loc, format!("file ends before {}", what())));
                };
                let loc = self.here();
                let v: f64 = if ty.is_integer() {
                    tok.parse::<i64>().map(|v| v as f64).map_err(|_| {
                        IoError::format(self.file, loc.clone(), format!("{tok:?} is not an integer ({})", what()))
                    })?
                } else {
                    tok.parse::<f64>().map_err(|_| {
                        IoError::format(self.file, loc.clone(), format!("{tok:?} is not a number ({})", what()))
                    })?
                };
                Ok(v)
            }
        }
    }
}

/// Parsed body: the kept elements by name.
struct Parsed {
    elements: Vec<(String, ElementData)>,
    comments_mark_linear: bool,
}

impl Parsed {
    fn get(&self, name: &str) -> Option<&ElementData> {
        self.elements.iter().find(|(n, _)| n == name).map(|(_, e)| e)
    }
}

fn parse_body(bytes: &[u8], file: &str, keep: &[&str]) -> Result<Parsed, IoError> {
    let header = parse_header(bytes, file)?;
    let mut r = BodyReader { bytes, pos: header.body_start, body: header.body, line: 0, file };
    if header.body == Body::Ascii {
        r.line = bytes[..header.body_start].iter().filter(|&&b| b == b'\n').count() + 1;
    }
    let mut out = Vec::new();
    for el in &header.elements {
        if el.props.is_empty() {
            continue; // nothing to read, whatever the count
        }
        // The least number of bytes one row can take: binary scalars and list counts have
        // fixed sizes; an ascii value is at least one character plus a separator.
        let min_row: u64 = match header.body {
            Body::BinaryLe => el
                .props
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(s) => s.size() as u64,
                    Kind::List { count, .. } => count.size() as u64,
                })
                .sum(),
            Body::Ascii => 2 * el.props.len() as u64 - 1,
        };
        let need = el.count.saturating_mul(min_row);
        if need > r.remaining() as u64 + 1 {
            return Err(IoError::format(
                file,
                Location::Line(el.line),
                format!(
                    "element {} declares {} rows needing at least {need} bytes but only {} remain",
                    el.name,
                    el.count,
                    r.remaining()
                ),
            ));
        }
        let count = el.count as usize;
        let kept = keep.contains(&el.name.as_str()) && !out.iter().any(|(n, _): &(String, ElementData)| *n == el.name);
        let mut data = ElementData { count, scalars: Vec::new(), lists: Vec::new(), start: r.here() };
        if kept {
            for p in &el.props {
                match p.kind {
                    Kind::Scalar(t) => data.scalars.push((p.name.clone(), t, Vec::with_capacity(count))),
                    Kind::List { .. } => data.lists.push((p.name.clone(), Vec::with_capacity(count), Vec::new())),
                }
            }
        }
        for row in 0..count {
            let (mut si, mut li) = (0, 0);
            for p in &el.props {
                let what = || format!("element {} row {row} property {}", el.name, p.name);
                match p.kind {
                    Kind::Scalar(s) => {
                        let v = r.read(s, &what)?;
                        if kept {
                            data.scalars[si].2.push(v);
                            si += 1;
                        }
                    }
                    Kind::List { count: ct, item } => {
                        let at = r.here();
                        let n = r.read(ct, &what)?;
                        if !(n >= 0.0 && n.fract() == 0.0) {
                            return Err(IoError::format(file, at, format!("negative list length {n} in {}", what())));
                        }
                        let min_item = if header.body == Body::BinaryLe { item.size() } else { 2 } as f64;
                        if n * min_item > r.remaining() as f64 + 1.0 {
                            return Err(IoError::format(
                                file,
                                at,
                                format!("list of {n} values in {} runs past the end of the file", what()),
                            ));
                        }
                        let n = n as usize;
                        if kept {
                            data.lists[li].1.push(n as u32);
                            data.lists[li].2.reserve(n);
                        }
                        for _ in 0..n {
                            let v = r.read(item, &what)?;
                            if kept {
                                data.lists[li].2.push(v);
                            }
                        }
                        if kept {
                            li += 1;
                        }
                    }
                }
            }
        }
        if kept {
            out.push((el.name.clone(), data));
        }
    }
    let rest = &bytes[r.pos..];
    if let Some(k) = rest.iter().position(|b| !b.is_ascii_whitespace()) {
        return Err(IoError::format(
            file,
            Location::Byte((r.pos + k) as u64),
            format!("{} unexpected bytes after the last element", rest.len() - k),
        ));
    }
    let header_text = String::from_utf8_lossy(&bytes[..header.body_start]);
    let comments_mark_linear = header_text.lines().any(|l| l.trim() == "comment strandhead colors linear");
    Ok(Parsed { elements: out, comments_mark_linear })
}

fn positions(v: &ElementData, file: &str) -> Result<Vec<Vec3>, IoError> {
    let (Some(x), Some(y), Some(z)) = (v.scalar("x"), v.scalar("y"), v.scalar("z")) else {
        return Err(IoError::format(file, v.start.clone(), "vertex element lacks x, y or z"));
    };
    let mut out = Vec::with_capacity(v.count);
    for i in 0..v.count {
        let p = Vec3::new(x[i] as f32, y[i] as f32, z[i] as f32);
        if !p.is_finite() {
            return Err(IoError::format(file, v.start.clone(), format!("vertex {i} position is not finite ({p})")));
        }
        out.push(p);
    }
    Ok(out)
}

fn index(v: f64, nv: usize, file: &str, at: &Location, what: &dyn Fn() -> String) -> Result<u32, IoError> {
    if v >= 0.0 && v.fract() == 0.0 && v < nv as f64 {
        Ok(v as u32)
    } else {
        Err(IoError::format(file, at.clone(), format!("{} = {v} is not a vertex index below {nv}", what())))
    }
}

/// Parses strands (with any per-strand attributes) from PLY bytes; `name` labels errors.
pub fn parse_groom(bytes: &[u8], name: &str) -> Result<Groom, IoError> {
    let parsed = parse_body(bytes, name, &["vertex", "edge", "strand"])?;
    let vertex = parsed.get("vertex").ok_or_else(|| IoError::format(name, Location::File, "no vertex element"))?;
    let pts = positions(vertex, name)?;
    let nv = pts.len();
    if let Some(st) = parsed.get("strand") {
        let counts =
            st.scalar("count").ok_or_else(|| IoError::format(name, st.start.clone(), "strand element lacks count"))?;
        let mut offsets = Vec::with_capacity(st.count + 1);
        offsets.push(0usize);
        let mut total = 0f64;
        for (i, &c) in counts.iter().enumerate() {
            total += c;
            if !(c >= 0.0 && c.fract() == 0.0) || total > nv as f64 {
                return Err(IoError::format(
                    name,
                    Location::Strand { strand: i, byte: None },
                    format!("strand point count {c} is negative or runs past the {nv} vertices"),
                ));
            }
            offsets.push(total as usize);
        }
        if total as usize != nv {
            return Err(IoError::format(
                name,
                st.start.clone(),
                format!("strand counts add up to {total} but there are {nv} vertices"),
            ));
        }
        let strands =
            StrandSet::from_parts(pts, offsets).map_err(|e| IoError::format(name, Location::File, e.to_string()))?;
        let col = |n: &str| st.scalar(n).map(|v| v.iter().map(|&x| x as f32).collect::<Vec<f32>>());
        let mut g = Groom::new(strands);
        if let (Some(r), Some(gr), Some(b)) = (col("red"), col("green"), col("blue")) {
            let space = if parsed.comments_mark_linear { ColorSpace::Linear } else { ColorSpace::Srgb };
            g.colors = Some(StrandColors { rgb: (0..r.len()).map(|i| [r[i], gr[i], b[i]]).collect(), space });
        }
        g.widths = col("width");
        if let (Some(u), Some(v)) = (col("root_u"), col("root_v")) {
            g.root_uv = Some(u.iter().zip(&v).map(|(&a, &b)| [a, b]).collect());
        }
        if let Some(m) = g.problem() {
            return Err(IoError::format(name, st.start.clone(), m));
        }
        return Ok(g);
    }
    let Some(edge) = parsed.get("edge") else {
        return Err(IoError::unsupported(
            name,
            Location::File,
            "PLY with vertices but neither an edge nor a strand element: strands cannot be told apart",
        ));
    };
    let (Some(a), Some(b)) = (edge.scalar("vertex1"), edge.scalar("vertex2")) else {
        return Err(IoError::format(name, edge.start.clone(), "edge element lacks vertex1 or vertex2"));
    };
    let mut strands = StrandSet::with_capacity(0, edge.count + 1);
    let mut current: Vec<Vec3> = Vec::new();
    let mut last: Option<u32> = None;
    for e in 0..edge.count {
        let what = || format!("edge {e}");
        let i = index(a[e], nv, name, &edge.start, &what)?;
        let j = index(b[e], nv, name, &edge.start, &what)?;
        if last != Some(i) {
            if !current.is_empty() {
                strands.push_strand(&current);
                current.clear();
            }
            current.push(pts[i as usize]);
        }
        current.push(pts[j as usize]);
        last = Some(j);
    }
    if !current.is_empty() {
        strands.push_strand(&current);
    }
    Ok(Groom::new(strands))
}

/// Parses strands from PLY bytes (attributes dropped); `name` labels errors.
pub fn parse_strands(bytes: &[u8], name: &str) -> Result<StrandSet, IoError> {
    parse_groom(bytes, name).map(|g| g.strands)
}

/// Parses a mesh (with normals, colours and other vertex properties) from PLY bytes.
pub fn parse_mesh(bytes: &[u8], name: &str) -> Result<MeshData, IoError> {
    let parsed = parse_body(bytes, name, &["vertex", "face"])?;
    let vertex = parsed.get("vertex").ok_or_else(|| IoError::format(name, Location::File, "no vertex element"))?;
    let pts = positions(vertex, name)?;
    let nv = pts.len();
    let mut faces = Vec::new();
    if let Some(face) = parsed.get("face") {
        let Some((_, lens, vals)) = face.lists.iter().find(|(n, _, _)| n == "vertex_indices" || n == "vertex_index")
        else {
            return Err(IoError::format(name, face.start.clone(), "face element lacks a vertex_indices list"));
        };
        faces.reserve(vals.len().saturating_sub(2 * lens.len()));
        let mut k = 0usize;
        for (f, &n) in lens.iter().enumerate() {
            let what = || format!("face {f}");
            let poly = &vals[k..k + n as usize];
            k += n as usize;
            if n < 3 {
                return Err(IoError::format(name, face.start.clone(), format!("face {f} has {n} corners (needs 3)")));
            }
            let first = index(poly[0], nv, name, &face.start, &what)?;
            for w in poly[1..].windows(2) {
                faces.push([
                    first,
                    index(w[0], nv, name, &face.start, &what)?,
                    index(w[1], nv, name, &face.start, &what)?,
                ]);
            }
        }
    }
    let mut out = MeshData::new(TriMesh::new(pts, faces));
    let get3 = |a: &str, b: &str, c: &str| match (vertex.scalar(a), vertex.scalar(b), vertex.scalar(c)) {
        (Some(x), Some(y), Some(z)) => Some((x, y, z)),
        _ => None,
    };
    if let Some((x, y, z)) = get3("nx", "ny", "nz") {
        out.normals = Some((0..nv).map(|i| Vec3::new(x[i] as f32, y[i] as f32, z[i] as f32)).collect());
    }
    if let Some((r, g, b)) = get3("red", "green", "blue") {
        // Integer colours are 8-bit (0..255) by convention; float colours are taken as
        // given, in [0, 1].
        let scale = match vertex.scalar_type("red") {
            Some(Scalar::F32 | Scalar::F64) => 1.0,
            Some(Scalar::U16) => 1.0 / 65535.0,
            _ => 1.0 / 255.0,
        };
        out.colors = Some((0..nv).map(|i| [r[i], g[i], b[i]].map(|v| (v * scale) as f32)).collect());
    }
    const STANDARD: [&str; 9] = ["x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"];
    for (n, _, v) in &vertex.scalars {
        if !STANDARD.contains(&n.as_str()) {
            out.attributes.push((n.clone(), v.iter().map(|&x| x as f32).collect()));
        }
    }
    Ok(out)
}

fn push_f32s(out: &mut Vec<u8>, vals: &[f32]) {
    for v in vals {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Encodes a groom as binary little-endian PLY (see the module docs for the layout).
pub fn encode_groom(groom: &Groom, name: &str) -> Result<Vec<u8>, IoError> {
    groom.validate(name)?;
    let s = &groom.strands;
    let nv = s.num_points();
    if nv > i32::MAX as usize {
        return Err(IoError::invalid(name, format!("{nv} vertices do not fit int32 edge indices")));
    }
    let segments: usize = s.iter().map(|p| p.len().saturating_sub(1)).sum();
    let mut h =
        String::from("ply\nformat binary_little_endian 1.0\ncomment strandhead strands: vertex + edge + strand\n");
    if groom.colors.is_some() {
        h.push_str("comment strandhead colors linear\n");
    }
    h.push_str(&format!("element vertex {nv}\nproperty float x\nproperty float y\nproperty float z\n"));
    h.push_str(&format!("element edge {segments}\nproperty int vertex1\nproperty int vertex2\n"));
    h.push_str(&format!("element strand {}\nproperty uint count\n", s.num_strands()));
    if groom.colors.is_some() {
        h.push_str("property float red\nproperty float green\nproperty float blue\n");
    }
    if groom.widths.is_some() {
        h.push_str("property float width\n");
    }
    if groom.root_uv.is_some() {
        h.push_str("property float root_u\nproperty float root_v\n");
    }
    h.push_str("end_header\n");
    let mut out = Vec::with_capacity(h.len() + 12 * nv + 8 * segments + 28 * s.num_strands());
    out.extend_from_slice(h.as_bytes());
    push_f32s(&mut out, s.flat());
    for w in s.offsets().windows(2) {
        for j in w[0]..w[1].saturating_sub(1) {
            out.extend_from_slice(&(j as i32).to_le_bytes());
            out.extend_from_slice(&(j as i32 + 1).to_le_bytes());
        }
    }
    let colors = groom.colors.as_ref().map(|c| c.to_space(ColorSpace::Linear));
    for i in 0..s.num_strands() {
        let n =
            u32::try_from(s.strand_len(i)).map_err(|_| IoError::invalid(name, format!("strand {i} is too long")))?;
        out.extend_from_slice(&n.to_le_bytes());
        if let Some(c) = &colors {
            push_f32s(&mut out, &c[i]);
        }
        if let Some(w) = &groom.widths {
            push_f32s(&mut out, &[w[i]]);
        }
        if let Some(uv) = &groom.root_uv {
            push_f32s(&mut out, &uv[i]);
        }
    }
    Ok(out)
}

/// Encodes strands as binary little-endian PLY.
pub fn encode_strands(strands: &StrandSet, name: &str) -> Result<Vec<u8>, IoError> {
    encode_groom(&Groom::new(strands.clone()), name)
}

/// Encodes a triangle mesh (and extras) as binary little-endian PLY. Face groups are not
/// representable in PLY and are ignored.
pub fn encode_mesh(mesh: &TriMesh, extras: &MeshExtras<'_>, name: &str) -> Result<Vec<u8>, IoError> {
    validate(mesh, extras, name)?;
    let nv = mesh.positions.len();
    if nv > i32::MAX as usize {
        return Err(IoError::invalid(name, format!("{nv} vertices do not fit int32 face indices")));
    }
    let mut h = format!(
        "ply\nformat binary_little_endian 1.0\ncomment strandhead mesh\nelement vertex {nv}\n\
         property float x\nproperty float y\nproperty float z\n"
    );
    if extras.normals.is_some() {
        h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if extras.colors.is_some() {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    for a in &extras.attributes {
        h.push_str(&format!("property float {}\n", a.name));
    }
    h.push_str(&format!("element face {}\nproperty list uchar int vertex_indices\nend_header\n", mesh.faces.len()));
    let row = 12
        + 12 * extras.normals.is_some() as usize
        + 3 * extras.colors.is_some() as usize
        + 4 * extras.attributes.len();
    let mut out = Vec::with_capacity(h.len() + row * nv + 13 * mesh.faces.len());
    out.extend_from_slice(h.as_bytes());
    let colors = extras.colors.map(|c| {
        c.rgb
            .iter()
            .map(|&v| {
                crate::color::convert_rgb(v, c.space, ColorSpace::Srgb)
                    .map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
            })
            .collect::<Vec<_>>()
    });
    for i in 0..nv {
        push_f32s(&mut out, &mesh.positions[i].to_array());
        if let Some(n) = extras.normals {
            push_f32s(&mut out, &n[i].to_array());
        }
        if let Some(c) = &colors {
            out.extend_from_slice(&c[i]);
        }
        for a in &extras.attributes {
            push_f32s(&mut out, &[a.values[i]]);
        }
    }
    for f in &mesh.faces {
        out.push(3);
        for &i in f {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    Ok(out)
}
