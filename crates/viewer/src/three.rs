//! three.js for the viewer: fetched once from the npm registry with `npm pack` (npm is the
//! client that knows how to reach it), checked against a pinned sha256, and the two files
//! the page needs unpacked into the cache. The page then carries them inline, so opening it
//! fetches nothing.

use crate::ViewerError;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The npm package fetched.
pub const THREE_SPEC: &str = "three@0.160.0";
/// File `npm pack` writes.
pub const THREE_TGZ: &str = "three-0.160.0.tgz";
/// sha256 of that tarball (the registry's published tarball; npm checks its own sha512).
pub const THREE_SHA256: &str = "1ee2f935c4f555814b388e87b5ef78a44856bd2e9d0feb88643a6e193fb42856";
/// Cache folder name.
pub const CACHE_FOLDER: &str = "three-0.160.0";
/// Files taken from the tarball: (path inside it, file name in the cache).
const FILES: [(&str, &str); 3] = [
    ("package/build/three.module.min.js", "three.module.min.js"),
    ("package/examples/jsm/controls/OrbitControls.js", "OrbitControls.js"),
    ("package/LICENSE", "LICENSE"),
];

/// The three.js sources the page inlines.
#[derive(Clone, Debug)]
pub struct ThreeJs {
    /// `build/three.module.min.js`.
    pub module: String,
    /// `examples/jsm/controls/OrbitControls.js` (imports from "three").
    pub orbit_controls: String,
    /// three.js's MIT licence text, kept beside the code in the page.
    pub license: String,
}

/// `$STRANDHEAD_HOME/web` or `~/.cache/strandhead/web`.
pub fn cache_dir() -> Result<PathBuf, ViewerError> {
    if let Some(h) = std::env::var_os("STRANDHEAD_HOME").filter(|s| !s.is_empty()) {
        return Ok(PathBuf::from(h).join("web"));
    }
    match std::env::var_os("HOME").filter(|s| !s.is_empty()) {
        Some(home) => Ok(PathBuf::from(home).join(".cache/strandhead/web")),
        None => Err(ViewerError::Three("neither STRANDHEAD_HOME nor HOME is set, so there is no cache".into())),
    }
}

impl ThreeJs {
    /// Loads three.js from the cache, fetching it first when it is not there.
    pub fn locate_or_fetch() -> Result<ThreeJs, ViewerError> {
        let cache = cache_dir()?;
        let dir = cache.join(CACHE_FOLDER);
        if !FILES.iter().all(|(_, f)| dir.join(f).is_file()) {
            eprintln!("fetching {THREE_SPEC} for viewer.html into {} (once)", dir.display());
            fetch_into(&cache)?;
        }
        ThreeJs::at(&dir)
    }

    /// Loads the unpacked files from `dir`.
    pub fn at(dir: &Path) -> Result<ThreeJs, ViewerError> {
        let read = |f: &str| {
            std::fs::read_to_string(dir.join(f))
                .map_err(|e| ViewerError::Three(format!("{}: {e}", dir.join(f).display())))
        };
        Ok(ThreeJs { module: read(FILES[0].1)?, orbit_controls: read(FILES[1].1)?, license: read(FILES[2].1)? })
    }
}

/// Runs `npm pack`, checks the tarball and unpacks [`FILES`] into `cache/CACHE_FOLDER`
/// (written to a temporary folder, then renamed, so readers never see half of it).
fn fetch_into(cache: &Path) -> Result<(), ViewerError> {
    std::fs::create_dir_all(cache).map_err(|e| ViewerError::Three(format!("{}: {e}", cache.display())))?;
    let tmp = cache.join(format!(".fetch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| ViewerError::Three(format!("{}: {e}", tmp.display())))?;
    let result = (|| {
        let out = Command::new("npm")
            .args(["pack", THREE_SPEC, "--silent", "--pack-destination"])
            .arg(&tmp)
            .output()
            .map_err(|e| {
            ViewerError::Three(format!("could not run npm ({e}); install Node.js and npm, or {}", manual()))
        })?;
        if !out.status.success() {
            return Err(ViewerError::Three(format!(
                "npm pack {THREE_SPEC} failed: {}; {}",
                String::from_utf8_lossy(&out.stderr).trim(),
                manual()
            )));
        }
        let tgz = std::fs::read(tmp.join(THREE_TGZ)).map_err(|e| ViewerError::Three(format!("{THREE_TGZ}: {e}")))?;
        let hex: String = Sha256::digest(&tgz).iter().map(|b| format!("{b:02x}")).collect();
        if hex != THREE_SHA256 {
            return Err(ViewerError::Three(format!(
                "{THREE_TGZ} has sha256 {hex}, expected {THREE_SHA256}; refusing it"
            )));
        }
        let files = untar_gz(&tgz, &FILES.map(|f| f.0))?;
        let unpacked = tmp.join(CACHE_FOLDER);
        std::fs::create_dir_all(&unpacked).map_err(|e| ViewerError::Three(e.to_string()))?;
        for ((_, name), bytes) in FILES.iter().zip(files) {
            std::fs::write(unpacked.join(name), bytes).map_err(|e| ViewerError::Three(format!("{name}: {e}")))?;
        }
        let dest = cache.join(CACHE_FOLDER);
        if std::fs::rename(&unpacked, &dest).is_err() && !dest.join(FILES[0].1).is_file() {
            return Err(ViewerError::Three(format!("could not move the unpacked files to {}", dest.display())));
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

fn manual() -> String {
    format!("to install by hand: `npm pack {THREE_SPEC}`, check its sha256 is {THREE_SHA256}, and unpack {} to the cache folder {CACHE_FOLDER}/",
        FILES.iter().map(|f| f.0).collect::<Vec<_>>().join(", "))
}

/// The contents of the entries `wanted` of a gzip-compressed tar archive, in that order.
pub(crate) fn untar_gz(tgz: &[u8], wanted: &[&str]) -> Result<Vec<Vec<u8>>, ViewerError> {
    let mut tar = Vec::new();
    flate2::read::GzDecoder::new(tgz)
        .read_to_end(&mut tar)
        .map_err(|e| ViewerError::Three(format!("{THREE_TGZ} is not gzip: {e}")))?;
    let mut found: Vec<Option<Vec<u8>>> = vec![None; wanted.len()];
    let mut at = 0;
    while at + 512 <= tar.len() {
        let h = &tar[at..at + 512];
        if h.iter().all(|&b| b == 0) {
            break;
        }
        let field = |r: std::ops::Range<usize>| {
            let f = &h[r];
            String::from_utf8_lossy(&f[..f.iter().position(|&b| b == 0).unwrap_or(f.len())]).into_owned()
        };
        let size_text = field(124..136);
        let size = usize::from_str_radix(size_text.trim(), 8)
            .map_err(|_| ViewerError::Three(format!("tar header at byte {at} has a bad size {size_text:?}")))?;
        let mut name = field(0..100);
        if &h[257..262] == b"ustar" && h[345] != 0 {
            name = format!("{}/{name}", field(345..500));
        }
        let start = at + 512;
        let end = start.checked_add(size).filter(|&e| e <= tar.len());
        let end = end.ok_or_else(|| ViewerError::Three(format!("tar entry {name} runs past the end")))?;
        if let Some(i) = wanted.iter().position(|w| *w == name) {
            found[i] = Some(tar[start..end].to_vec());
        }
        at = start + size.div_ceil(512) * 512;
    }
    found
        .into_iter()
        .zip(wanted)
        .map(|(f, w)| f.ok_or_else(|| ViewerError::Three(format!("{w} is not in {THREE_TGZ}"))))
        .collect()
}
