//! Reading MakeHuman data: the base mesh (`3dobjs/base.obj`, quads, decimetres), morph
//! targets (`*.target.gz`: gzip text, one `vertex dx dy dz` per line) and the modifier
//! catalogue (`targets/target.json`). Parsed files are cached in memory per path, since a
//! head build reads the same macro targets again and again.

use crate::HeadError;
use flate2::read::GzDecoder;
use glam::Vec3;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// Largest asset file we read into memory (the biggest MPFB2 file is ~3 MB).
const MAX_FILE_BYTES: u64 = 64 << 20;

/// MakeHuman's base mesh as shipped: positions in decimetres, polygon faces with the
/// OBJ group each belongs to.
#[derive(Debug)]
pub struct BaseMesh {
    pub positions: Vec<Vec3>,
    /// Faces as vertex indices (quads in practice).
    pub faces: Vec<Vec<u32>>,
    /// Index into `groups` per face.
    pub face_group: Vec<u16>,
    pub groups: Vec<String>,
}

impl BaseMesh {
    /// Faces of one OBJ group.
    pub fn group_faces(&self, name: &str) -> Vec<&[u32]> {
        let Some(g) = self.groups.iter().position(|n| n == name) else { return Vec::new() };
        self.faces.iter().zip(&self.face_group).filter(|(_, &fg)| fg as usize == g).map(|(f, _)| f.as_slice()).collect()
    }
}

/// One morph target: sparse per-vertex offsets in decimetres.
#[derive(Debug)]
pub struct Target {
    pub indices: Vec<u32>,
    pub deltas: Vec<Vec3>,
}

fn read_limited(path: &Path) -> Result<Vec<u8>, HeadError> {
    let f = std::fs::File::open(path).map_err(|e| HeadError::io(path, e))?;
    let len = f.metadata().map_err(|e| HeadError::io(path, e))?.len();
    if len > MAX_FILE_BYTES {
        return Err(HeadError::parse(path, 0, format!("file is {len} bytes, more than any MakeHuman asset")));
    }
    let mut buf = Vec::with_capacity(len as usize);
    f.take(MAX_FILE_BYTES).read_to_end(&mut buf).map_err(|e| HeadError::io(path, e))?;
    Ok(buf)
}

/// Parses an OBJ with `v`, `g` and `f` records (other records are skipped).
pub fn parse_base_obj(path: &Path) -> Result<BaseMesh, HeadError> {
    let bytes = read_limited(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| HeadError::parse(path, 0, format!("not UTF-8: {e}")))?;
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut face_group = Vec::new();
    let mut groups: Vec<String> = vec!["default".into()];
    let mut current = 0u16;
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_ascii_whitespace();
        match it.next() {
            Some("v") => {
                let mut c = [0f32; 3];
                for v in &mut c {
                    *v = it
                        .next()
                        .and_then(|s| s.parse().ok())
                        .filter(|x: &f32| x.is_finite())
                        .ok_or_else(|| HeadError::parse(path, ln + 1, "vertex needs three finite numbers"))?;
                }
                positions.push(Vec3::from_array(c));
            }
            Some("g") => {
                let name = it.next().unwrap_or("default").to_string();
                current = match groups.iter().position(|g| *g == name) {
                    Some(i) => i as u16,
                    None => {
                        groups.push(name);
                        (groups.len() - 1) as u16
                    }
                };
            }
            Some("f") => {
                let mut f = Vec::with_capacity(4);
                for tok in it {
                    let idx: i64 = tok
                        .split('/')
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| HeadError::parse(path, ln + 1, format!("bad face index `{tok}`")))?;
                    // OBJ indices are 1-based; negative ones count back from the end.
                    let i = if idx < 0 { positions.len() as i64 + idx } else { idx - 1 };
                    if i < 0 || i as usize >= positions.len() {
                        return Err(HeadError::parse(path, ln + 1, format!("face index {idx} out of range")));
                    }
                    f.push(i as u32);
                }
                if f.len() < 3 {
                    return Err(HeadError::parse(path, ln + 1, "face with fewer than 3 vertices"));
                }
                faces.push(f);
                face_group.push(current);
            }
            _ => {}
        }
    }
    if faces.is_empty() {
        return Err(HeadError::parse(path, 0, "no faces"));
    }
    Ok(BaseMesh { positions, faces, face_group, groups })
}

/// Parses a `.target.gz` file, refusing indices at or above `num_vertices`.
pub fn parse_target(path: &Path, num_vertices: usize) -> Result<Target, HeadError> {
    let gz = read_limited(path)?;
    let mut text = String::new();
    GzDecoder::new(gz.as_slice())
        .take(MAX_FILE_BYTES)
        .read_to_string(&mut text)
        .map_err(|e| HeadError::parse(path, 0, format!("not a gzip text file: {e}")))?;
    let mut indices = Vec::new();
    let mut deltas = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_ascii_whitespace();
        let bad = || HeadError::parse(path, ln + 1, "expected `vertex dx dy dz`");
        let i: usize = it.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        if i >= num_vertices {
            return Err(HeadError::parse(path, ln + 1, format!("vertex {i} out of range ({num_vertices} vertices)")));
        }
        let mut d = [0f32; 3];
        for v in &mut d {
            *v = it.next().and_then(|s| s.parse().ok()).filter(|x: &f32| x.is_finite()).ok_or_else(bad)?;
        }
        indices.push(i as u32);
        deltas.push(Vec3::from_array(d));
    }
    Ok(Target { indices, deltas })
}

type Cache<T> = Mutex<HashMap<PathBuf, Arc<T>>>;

fn cached<T>(
    cache: &'static OnceLock<Cache<T>>,
    path: &Path,
    load: impl FnOnce() -> Result<T, HeadError>,
) -> Result<Arc<T>, HeadError> {
    let map = cache.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = map.lock().unwrap_or_else(|p| p.into_inner()).get(path) {
        return Ok(t.clone());
    }
    // Load outside the lock so parallel loads of different files do not serialise.
    let t = Arc::new(load()?);
    map.lock().unwrap_or_else(|p| p.into_inner()).insert(path.to_path_buf(), t.clone());
    Ok(t)
}

/// The base mesh at `path`, parsed once per process.
pub fn base_mesh(path: &Path) -> Result<Arc<BaseMesh>, HeadError> {
    static CACHE: OnceLock<Cache<BaseMesh>> = OnceLock::new();
    cached(&CACHE, path, || parse_base_obj(path))
}

/// The target at `path`, parsed once per process.
pub fn target(path: &Path, num_vertices: usize) -> Result<Arc<Target>, HeadError> {
    static CACHE: OnceLock<Cache<Target>> = OnceLock::new();
    cached(&CACHE, path, || parse_target(path, num_vertices))
}

/// One detail modifier from `target.json`: the targets used at negative and at positive
/// values (both sides for sided modifiers). One-sided modifiers have no negative targets.
#[derive(Clone, Debug, PartialEq)]
pub struct Modifier {
    pub negative: Vec<String>,
    pub positive: Vec<String>,
}

/// `"<group>/<modifier>"` → [`Modifier`], with target names as paths relative to
/// `targets/` (without `.target.gz`).
pub fn modifier_catalog(path: &Path) -> Result<Arc<BTreeMap<String, Modifier>>, HeadError> {
    static CACHE: OnceLock<Cache<BTreeMap<String, Modifier>>> = OnceLock::new();
    cached(&CACHE, path, || parse_catalog(path))
}

fn parse_catalog(path: &Path) -> Result<BTreeMap<String, Modifier>, HeadError> {
    let bytes = read_limited(path)?;
    let v: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|e| HeadError::parse(path, e.line(), e.to_string()))?;
    let groups = v.as_object().ok_or_else(|| HeadError::parse(path, 0, "expected an object of groups"))?;
    let mut out = BTreeMap::new();
    for (group, g) in groups {
        let Some(cats) = g.get("categories").and_then(|c| c.as_array()) else { continue };
        for c in cats {
            let Some(name) = c.get("name").and_then(|n| n.as_str()) else { continue };
            let full = |t: &str| format!("{group}/{t}");
            let m = if let Some(op) = c.get("opposites").and_then(|o| o.as_object()) {
                let pick = |sign: &str| -> Vec<String> {
                    ["left", "right", "unsided"]
                        .iter()
                        .filter_map(|side| op.get(&format!("{sign}-{side}")).and_then(|s| s.as_str()))
                        .filter(|s| !s.is_empty())
                        .map(full)
                        .collect()
                };
                Modifier { negative: pick("negative"), positive: pick("positive") }
            } else {
                let targets: Vec<String> = c
                    .get("targets")
                    .and_then(|t| t.as_array())
                    .map(|a| a.iter().filter_map(|s| s.as_str()).map(full).collect())
                    .unwrap_or_default();
                // Without `opposites` a category is one-sided: one target, or the same
                // target on both sides. Anything else is ambiguous and not offered.
                let unsided = |t: &String| {
                    let n = t.rsplit('/').next().unwrap_or(t);
                    n.strip_prefix("l-").or_else(|| n.strip_prefix("r-")).unwrap_or(n).to_string()
                };
                if targets.iter().any(|t| unsided(t) != unsided(&targets[0])) {
                    continue;
                }
                Modifier { negative: Vec::new(), positive: targets }
            };
            if !m.positive.is_empty() {
                out.insert(format!("{group}/{name}"), m);
            }
        }
    }
    Ok(out)
}
