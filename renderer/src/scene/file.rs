//! The compact on-disk form of a scene: a `.reel` file.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `REELSCN\0` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 4 | CRC-32 of the body |
//! | 8 | body length in bytes |
//! | … | body: the [`SceneDesc`] in `postcard` encoding — arrays of `f32`/`f64`/`u32` as raw little-endian values, lengths as varints |
//!
//! Loading checks magic, version, length and checksum, then runs [`SceneDesc::validate`], so a
//! truncated or stale file is refused with a message rather than rendered wrong. Saving goes through
//! [`crate::fs::write_atomic`] (unique temporary file beside the target, synced, renamed).

use std::path::Path;

use super::desc::{FORMAT_VERSION, SceneDesc};
use super::error::SceneError;

const MAGIC: &[u8; 8] = b"REELSCN\0";
const HEADER_LEN: usize = 24;

impl SceneDesc {
    /// Encodes the scene as `.reel` bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        // Serializing plain data into a Vec cannot fail: every type here is serde-derived with
        // no maps keyed by non-strings, so postcard's only error (buffer full) cannot happen.
        let body = postcard::to_stdvec(self).unwrap_or_default();
        let mut out = Vec::with_capacity(HEADER_LEN + body.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }

    /// Decodes `.reel` bytes; `path` names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, SceneError> {
        let corrupt = |why: &str| SceneError::Corrupt {
            path: path.to_path_buf(),
            why: why.into(),
        };
        if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
            return Err(corrupt(
                "missing the REELSCN header (is this a USD file? run 'reel flatten' first)",
            ));
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(SceneError::Version {
                path: path.to_path_buf(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let crc = u32_at(12);
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&bytes[16..24]);
        let len = u64::from_le_bytes(len_bytes);
        let body = &bytes[HEADER_LEN..];
        if body.len() as u64 != len {
            return Err(corrupt(&format!(
                "body is {} bytes, header says {len} (truncated?)",
                body.len()
            )));
        }
        if crc32fast::hash(body) != crc {
            return Err(corrupt("checksum mismatch"));
        }
        let scene: SceneDesc =
            postcard::from_bytes(body).map_err(|e| corrupt(&format!("undecodable body: {e}")))?;
        scene.validate()?;
        Ok(scene)
    }

    /// Writes the scene to `path` atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        let io = |source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        };
        crate::fs::write_bytes_atomic(path, &self.to_bytes()).map_err(io)
    }

    /// Reads and validates a `.reel` file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }
}
