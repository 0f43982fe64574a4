//! Atomic file output (the workspace's one implementation is in strandhead-geom: bytes go
//! to a temporary file in the destination's folder, flushed and renamed over the
//! destination), with errors that name the path.

use crate::IoError;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temp file in the same folder, fsync, rename:
/// [`strandhead_geom::fs::write_atomic`]).
///
/// Errors name the path; on any failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    strandhead_geom::fs::write_atomic(path, bytes).map_err(|cause| IoError::Os { path: path.to_path_buf(), cause })
}

/// Reads a whole file, with an error naming the path.
pub fn read_file(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|cause| IoError::Os { path: path.to_path_buf(), cause })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_without_leaving_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn failure_names_path_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("missing_folder").join("a.bin");
        let e = write_atomic(&p, b"x").unwrap_err();
        assert!(e.to_string().contains("missing_folder"), "{e}");
        // Renaming onto a directory fails after the temp file was written: it must be cleaned up.
        let d = dir.path().join("adir");
        std::fs::create_dir(&d).unwrap();
        std::fs::write(d.join("keep"), b"k").unwrap();
        assert!(write_atomic(&d, b"x").is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}
