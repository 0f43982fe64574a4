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

fn parent_of(out: &Path) -> PathBuf {
    match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

impl Staging {
    /// Creates `out`'s parent if needed and an empty staging folder beside `out`.
    pub fn new(out: &Path) -> Result<Self> {
        if out.exists() && !out.is_dir() {
            bail!("-o {}: exists and is not a folder", out.display());
        }
        let parent = parent_of(out);
        std::fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        let name = out.file_name().with_context(|| format!("-o {}: not a folder name", out.display()))?;
        let tmp = parent.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).with_context(|| format!("removing stale {}", tmp.display()))?;
        }
        std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        Ok(Self { tmp, out: out.to_path_buf(), committed: false })
    }

    /// Fails early (before minutes of work) when `out` cannot become a folder.
    pub fn probe(out: &Path) -> Result<()> {
        Staging::new(out).map(drop).with_context(|| format!("-o {}: cannot write there", out.display()))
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

/// `.NAME.partial` beside the output folder `out`: where an interrupted run keeps the
/// checkpoint it resumes from (removed once the folder is complete).
pub fn partial_dir(out: &Path) -> Result<PathBuf> {
    let name = out.file_name().with_context(|| format!("-o {}: not a folder name", out.display()))?;
    Ok(parent_of(out).join(format!(".{}.partial", name.to_string_lossy())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_staging_leaves_the_old_folder_and_a_commit_replaces_it() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("avatar");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("old.txt"), b"old").unwrap();
        {
            let s = Staging::new(&out).unwrap();
            std::fs::write(s.path().join("new.txt"), b"new").unwrap();
        }
        assert!(out.join("old.txt").is_file() && !out.join("new.txt").exists());
        let s = Staging::new(&out).unwrap();
        std::fs::write(s.path().join("new.txt"), b"new").unwrap();
        s.commit().unwrap();
        assert!(!out.join("old.txt").exists() && out.join("new.txt").is_file());
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("avatar")]);
        std::fs::write(d.path().join("file"), b"x").unwrap();
        let e = Staging::new(&d.path().join("file")).err().unwrap().to_string();
        assert!(e.contains("not a folder"), "{e}");
        assert_eq!(partial_dir(&out).unwrap(), d.path().join(".avatar.partial"));
    }
}
