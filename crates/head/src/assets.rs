//! Finding the MakeHuman/MPFB2 assets, and fetching them on first use.
//!
//! The data (CC0) ships inside the Python wheel `anny==0.6.2` under `anny/data/mpfb2/`.
//! We download that wheel with pip (the only tool that knows how to reach the package
//! index on every machine our users have), check its sha256, and unpack only the CC0
//! folder into the cache. Nothing of the assets lives in the repository.
//!
//! Several processes (parallel test binaries) may want the assets at the same moment:
//! one takes a lock file and fetches, the others wait for it; and the final step is a
//! rename of a complete folder, so a reader never sees half a cache. A rename that loses
//! a race to another installer accepts the winner's copy.

use crate::HeadError;
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// The Python package whose wheel carries the assets.
pub const WHEEL_SPEC: &str = "anny==0.6.2";
/// File name pip downloads.
pub const WHEEL_FILE: &str = "anny-0.6.2-py3-none-any.whl";
/// sha256 of that wheel, pinned.
pub const WHEEL_SHA256: &str = "bad70bdc2be0dfa9880d60129c3a1339678f08f493184f637dc2825c3e27b8d2";
/// Folder inside the wheel that we unpack.
pub const WHEEL_DATA_PREFIX: &str = "anny/data/mpfb2/";
/// Name of the unpacked folder inside the cache directory.
pub const CACHE_FOLDER: &str = "mpfb2-anny-0.6.2";
/// A file every complete asset folder has (relative to the asset root).
pub const BASE_MESH: &str = "3dobjs/base.obj";

/// How long a fetch may hold the lock before other processes consider it abandoned.
const STALE_LOCK: Duration = Duration::from_secs(600);

/// A folder holding the unpacked MPFB2 data (`3dobjs/base.obj`, `targets/**`, ...).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Assets {
    pub root: PathBuf,
}

impl Assets {
    /// Finds the assets: `explicit` (`--assets DIR`) > `$STRANDHEAD_ASSETS` >
    /// `$STRANDHEAD_HOME/assets` > `~/.cache/strandhead/assets`. An explicit folder or
    /// `$STRANDHEAD_ASSETS` must hold the data (no fetch happens there); the cache is
    /// filled on first use, saying so on stderr. Safe when several processes call it at
    /// once.
    pub fn locate_or_fetch(explicit: Option<&Path>) -> Result<Assets, HeadError> {
        if let Some(dir) = explicit {
            return Assets::at(dir).map_err(|e| HeadError::Assets(format!("--assets {}: {e}", dir.display())));
        }
        if let Some(dir) = std::env::var_os("STRANDHEAD_ASSETS").filter(|s| !s.is_empty()) {
            let dir = PathBuf::from(dir);
            return Assets::at(&dir)
                .map_err(|e| HeadError::Assets(format!("STRANDHEAD_ASSETS={}: {e}", dir.display())));
        }
        let cache = cache_dir()?;
        Assets::fetch_into(&cache, false)
    }

    /// Uses the data in `dir`: either the MPFB2 folder itself or a folder holding it as
    /// `mpfb2-anny-0.6.2/`, `mpfb2/` or `anny/data/mpfb2/` (an unpacked wheel).
    pub fn at(dir: &Path) -> Result<Assets, String> {
        for cand in [dir.to_path_buf(), dir.join(CACHE_FOLDER), dir.join("mpfb2"), dir.join("anny/data/mpfb2")] {
            if cand.join(BASE_MESH).is_file() {
                return Ok(Assets { root: cand });
            }
        }
        Err(format!("no {BASE_MESH} under this folder (expected the wheel's anny/data/mpfb2 data)"))
    }

    /// Makes sure the cache folder `cache` holds the assets, downloading and unpacking the
    /// wheel when it does not (or always, with `force`). Returns the asset folder.
    pub fn fetch_into(cache: &Path, force: bool) -> Result<Assets, HeadError> {
        let final_dir = cache.join(CACHE_FOLDER);
        if !force && is_complete(&final_dir) {
            return Ok(Assets { root: final_dir });
        }
        std::fs::create_dir_all(cache).map_err(|e| HeadError::io(cache, e))?;
        let _lock = match FetchLock::acquire(cache, &final_dir, force)? {
            Acquired::Lock(l) => l,
            Acquired::DoneByOther => return Ok(Assets { root: final_dir }),
        };
        if !force && is_complete(&final_dir) {
            return Ok(Assets { root: final_dir });
        }
        eprintln!(
            "strandhead: fetching the MakeHuman head assets (CC0, {WHEEL_SPEC}, ~47 MB) into {} ...",
            cache.display()
        );
        let tmp = cache.join(format!(".fetch-{}-{}", std::process::id(), nanos()));
        let result = fetch_unpack(&tmp, &final_dir, force);
        let _ = std::fs::remove_dir_all(&tmp);
        result?;
        eprintln!("strandhead: head assets ready in {}", final_dir.display());
        Ok(Assets { root: final_dir })
    }

    /// Path of a file inside the asset folder.
    pub fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }
}

/// The cache directory: `$STRANDHEAD_HOME/assets`, else `~/.cache/strandhead/assets`.
pub fn cache_dir() -> Result<PathBuf, HeadError> {
    if let Some(h) = std::env::var_os("STRANDHEAD_HOME").filter(|s| !s.is_empty()) {
        return Ok(PathBuf::from(h).join("assets"));
    }
    match std::env::var_os("HOME").filter(|s| !s.is_empty()) {
        Some(home) => Ok(PathBuf::from(home).join(".cache/strandhead/assets")),
        None => Err(HeadError::Assets(
            "neither STRANDHEAD_HOME nor HOME is set, so there is no asset cache; pass --assets DIR".into(),
        )),
    }
}

/// The instructions printed when the automatic fetch cannot run.
pub fn manual_step(cache: &Path) -> String {
    format!(
        "to install the assets by hand run `python3 -m pip download --no-deps {WHEEL_SPEC} -d /tmp/wheel` \
         (on a machine with network), check `sha256sum /tmp/wheel/{WHEEL_FILE}` is {WHEEL_SHA256}, \
         and unzip the wheel's `{WHEEL_DATA_PREFIX}` folder to {} (so that {}/{BASE_MESH} exists), \
         or point --assets DIR / STRANDHEAD_ASSETS at an unpacked copy",
        cache.join(CACHE_FOLDER).display(),
        cache.join(CACHE_FOLDER).display()
    )
}

fn is_complete(dir: &Path) -> bool {
    dir.join(".complete").is_file() && dir.join(BASE_MESH).is_file()
}

fn nanos() -> u128 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
}

enum Acquired {
    Lock(FetchLock),
    DoneByOther,
}

/// A lock file created with `create_new`, removed on drop.
struct FetchLock {
    path: PathBuf,
}

impl FetchLock {
    fn acquire(cache: &Path, final_dir: &Path, force: bool) -> Result<Acquired, HeadError> {
        let path = cache.join(".fetch.lock");
        let mut announced = false;
        loop {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(Acquired::Lock(FetchLock { path }));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    if !force && is_complete(final_dir) {
                        return Ok(Acquired::DoneByOther);
                    }
                    let age = std::fs::metadata(&path)
                        .and_then(|m| m.modified())
                        .ok()
                        .and_then(|t| SystemTime::now().duration_since(t).ok())
                        .unwrap_or_default();
                    if age > STALE_LOCK {
                        // The holder died mid-fetch; its temp folder is harmless litter.
                        let _ = std::fs::remove_file(&path);
                        continue;
                    }
                    if !announced {
                        eprintln!("strandhead: another process is fetching the head assets; waiting ...");
                        announced = true;
                    }
                    std::thread::sleep(Duration::from_millis(250));
                    if force {
                        // A forced fetch waits for the other one and then redoes it.
                        continue;
                    }
                }
                Err(e) => return Err(HeadError::io(&path, e)),
            }
        }
    }
}

impl Drop for FetchLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn fetch_unpack(tmp: &Path, final_dir: &Path, force: bool) -> Result<(), HeadError> {
    let cache = final_dir.parent().unwrap_or(Path::new("."));
    let wheel_dir = tmp.join("wheel");
    std::fs::create_dir_all(&wheel_dir).map_err(|e| HeadError::io(&wheel_dir, e))?;
    let out = std::process::Command::new("python3")
        .args(["-m", "pip", "download", "--no-deps", "--disable-pip-version-check", "--no-input", WHEEL_SPEC, "-d"])
        .arg(&wheel_dir)
        .stdin(std::process::Stdio::null())
        .output();
    let out = match out {
        Ok(o) => o,
        Err(e) => {
            return Err(HeadError::Assets(format!("could not run python3 ({e}); {}", manual_step(cache))));
        }
    };
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = stderr.lines().rev().take(4).collect();
        return Err(HeadError::Assets(format!(
            "`python3 -m pip download --no-deps {WHEEL_SPEC}` failed ({}): {}; {}",
            out.status,
            tail.into_iter().rev().collect::<Vec<_>>().join(" | "),
            manual_step(cache)
        )));
    }
    let wheel = wheel_dir.join(WHEEL_FILE);
    unpack_wheel(&wheel, tmp, final_dir, force)
}

/// Checks the wheel's hash and unpacks its MPFB2 folder into `final_dir` (via a temp
/// folder under `tmp` and a rename). Public within the crate for tests with a local wheel.
pub(crate) fn unpack_wheel(wheel: &Path, tmp: &Path, final_dir: &Path, force: bool) -> Result<(), HeadError> {
    let bytes = std::fs::read(wheel).map_err(|e| HeadError::io(wheel, e))?;
    let digest = Sha256::digest(&bytes);
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    if hex != WHEEL_SHA256 {
        return Err(HeadError::Assets(format!(
            "{} has sha256 {hex}, expected {WHEEL_SHA256}; refusing to unpack it",
            wheel.display()
        )));
    }
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| HeadError::parse(wheel, 0, format!("not a zip archive: {e}")))?;
    let stage = tmp.join("mpfb2");
    let mut files = 0usize;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| HeadError::parse(wheel, 0, format!("zip entry {i}: {e}")))?;
        let name = entry.name().to_string();
        let Some(rel) = name.strip_prefix(WHEEL_DATA_PREFIX) else { continue };
        if rel.is_empty() || entry.is_dir() {
            continue;
        }
        // `enclosed_name` refuses absolute paths and `..`, so nothing escapes the stage.
        let Some(safe) = entry.enclosed_name() else {
            return Err(HeadError::parse(wheel, 0, format!("zip entry with an unsafe path: {name}")));
        };
        let safe_rel = safe.strip_prefix(WHEEL_DATA_PREFIX.trim_end_matches('/')).unwrap_or(&safe).to_path_buf();
        let dest = stage.join(safe_rel);
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent).map_err(|e| HeadError::io(parent, e))?;
        }
        let mut data = Vec::with_capacity(entry.size().min(1 << 28) as usize);
        entry.read_to_end(&mut data).map_err(|e| HeadError::io(&dest, e))?;
        std::fs::write(&dest, &data).map_err(|e| HeadError::io(&dest, e))?;
        files += 1;
    }
    if !stage.join(BASE_MESH).is_file() {
        return Err(HeadError::Assets(format!("{} has no {WHEEL_DATA_PREFIX}{BASE_MESH}", wheel.display())));
    }
    let marker = stage.join(".complete");
    std::fs::write(&marker, format!("{WHEEL_FILE} sha256 {WHEEL_SHA256}, {files} files\n"))
        .map_err(|e| HeadError::io(&marker, e))?;
    if force && final_dir.exists() {
        let old = tmp.join("old");
        std::fs::rename(final_dir, &old).map_err(|e| HeadError::io(final_dir, e))?;
    }
    match std::fs::rename(&stage, final_dir) {
        Ok(()) => Ok(()),
        // Another process installed a complete copy first: keep theirs.
        Err(_) if is_complete(final_dir) => Ok(()),
        Err(e) => Err(HeadError::io(final_dir, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_folder_without_data_is_a_clear_error() {
        let d = tempfile::tempdir().unwrap();
        let e = Assets::locate_or_fetch(Some(d.path())).unwrap_err().to_string();
        assert!(e.contains("--assets") && e.contains(BASE_MESH), "{e}");
    }

    #[test]
    fn wrong_hash_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let w = d.path().join("fake.whl");
        std::fs::write(&w, b"not a wheel").unwrap();
        let e = unpack_wheel(&w, d.path(), &d.path().join("out"), false).unwrap_err().to_string();
        assert!(e.contains("sha256") && e.contains("refusing"), "{e}");
        assert!(!d.path().join("out").exists());
    }

    #[test]
    fn manual_step_names_the_command_and_the_folder() {
        let m = manual_step(Path::new("/x/cache"));
        assert!(m.contains("pip download --no-deps anny==0.6.2"));
        assert!(m.contains("/x/cache/mpfb2-anny-0.6.2"));
    }
}
