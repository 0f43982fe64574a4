//! Output folders written atomically: everything goes into a hidden staging folder next to
//! the destination, which replaces the destination only once it is complete. An error or
//! Ctrl-C before [`Staging::commit`] leaves the old folder (or nothing) under the final name.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// A staging folder for the output folder `out`.
pub struct Staging {
    tmp: PathBuf,
    out: PathBuf,
    committed: bool,
}

impl Staging {
    /// Creates `out`'s parent if needed and an empty staging folder beside `out`.
    pub fn new(out: &Path) -> Result<Self> {
        if out.exists() && !out.is_dir() {
            bail!("-o {}: exists and is not a folder", out.display());
        }
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        let name = out.file_name().with_context(|| format!("-o {}: not a folder name", out.display()))?;
        let tmp = parent.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).with_context(|| format!("removing stale {}", tmp.display()))?;
        }
        std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        Ok(Self { tmp, out: out.to_path_buf(), committed: false })
    }

    /// Where to write the files.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Puts the finished folder at `out`, replacing an existing folder only now.
    pub fn commit(mut self) -> Result<()> {
        let out = &self.out;
        if out.exists() {
            let name = out.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            let old = out.with_file_name(format!(".{name}.old-{}", std::process::id()));
            std::fs::rename(out, &old).with_context(|| format!("moving the old {} aside", out.display()))?;
            std::fs::rename(&self.tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
            std::fs::remove_dir_all(&old).with_context(|| format!("removing the old {}", old.display()))?;
        } else {
            std::fs::rename(&self.tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}
