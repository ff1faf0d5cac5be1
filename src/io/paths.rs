//! Output paths: every writer creates the folders above the file it writes, and
//! an I/O failure becomes one line naming the path (never a backend's debug text).

use std::path::{Path, PathBuf};

/// An output file or folder that could not be created or written.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot write: {reason}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    pub reason: std::io::Error,
}

/// Create `dir` and its parents (no error if it exists).
pub fn create_dir(dir: &Path) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(|reason| WriteError {
        path: dir.to_owned(),
        reason,
    })
}

/// Create the folder that will hold `file` (nothing to do for a bare file name).
pub fn create_parent(file: &Path) -> Result<(), WriteError> {
    match file.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => create_dir(dir),
        _ => Ok(()),
    }
}

/// Write `contents` to `file`, creating its folder first.
pub fn write_file(file: &Path, contents: impl AsRef<[u8]>) -> Result<(), WriteError> {
    create_parent(file)?;
    std::fs::write(file, contents).map_err(|reason| WriteError {
        path: file.to_owned(),
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_in_missing_folders_is_written_after_creating_them() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a/b/c.txt");
        write_file(&file, "x").unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    }

    #[test]
    fn an_unwritable_path_is_one_line_naming_it() {
        let e = write_file(Path::new("/proc/granflow-test/x.txt"), "x").unwrap_err();
        let line = e.to_string();
        assert!(line.starts_with("/proc/granflow-test"), "{line}");
        assert!(!line.contains('\n'), "{line}");
    }
}
