//! Atomic file writes, the one helper every writer of the crate uses (`.reel` scenes, EXR frames).
//!
//! [`write_atomic`] writes into a temporary file beside the target, flushes it to disk (`fsync`),
//! renames it over the target and syncs the folder, so a reader (or a render killed at any
//! moment) sees either the old file or the whole new one, never a torn one. The temporary name
//! is unique per call (`tempfile` picks random characters and creates it exclusively), so two
//! jobs writing the same output at once cannot write into each other's temporary file: the last
//! rename wins with a whole file.
//!
//! Temporary files are named `.<target name>.<random>` + [`TEMP_SUFFIX`]: hidden, and
//! recognisable, so a daemon can sweep the ones a killed process left behind
//! ([`is_temporary`]).

use std::io::{Seek, Write};
use std::path::Path;

/// How every temporary file of [`write_atomic`] ends.
pub const TEMP_SUFFIX: &str = ".reel-tmp";

/// Writes `path` atomically: `write` fills a fresh temporary file in the same folder, which is
/// synced and renamed into place. The folder is created when missing. On any error the
/// temporary file is removed and `path` is untouched.
pub fn write_atomic<F>(path: &Path, write: F) -> std::io::Result<()>
where
    F: FnOnce(&mut (dyn WriteSeek + '_)) -> std::io::Result<()>,
{
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)?;
    {
        let mut buffered = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut buffered)?;
        buffered.flush()?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    // The rename itself is durable only once the folder's entry is on disk.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see [`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// True for a file name [`write_atomic`] uses while writing (left behind only by a killed
/// process).
pub fn is_temporary(file_name: &str) -> bool {
    file_name.starts_with('.') && file_name.ends_with(TEMP_SUFFIX)
}

/// `Write + Seek`, as one object type: what [`write_atomic`] hands its writer (encoders such as
/// OpenEXR's seek back to fill in offset tables).
pub trait WriteSeek: Write + Seek {}
impl<T: Write + Seek> WriteSeek for T {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replace_whole_files_and_leave_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/a.bin");
        write_bytes_atomic(&path, b"first").unwrap();
        write_bytes_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path().join("sub"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.bin")]);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_bytes_atomic(&path, b"old").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("encoder failed"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "encoder failed");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn concurrent_writers_of_one_path_never_tear_it() {
        // Two jobs writing the same output: each uses its own temporary file, so the result is
        // one whole version, never a mix (with pid-only names both wrote into one file).
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.bin");
        std::thread::scope(|s| {
            for k in 0..4u8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..50 {
                        write_bytes_atomic(path, &vec![k; 64 * 1024]).unwrap();
                    }
                });
            }
        });
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), 64 * 1024);
        assert!(bytes.iter().all(|&b| b == bytes[0]));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn temporary_names_are_recognised() {
        assert!(is_temporary(".a.0001.exr.x7Yz12.reel-tmp"));
        assert!(!is_temporary("a.0001.exr"));
    }
}
