//! Errors of the scene format.

use std::path::PathBuf;

/// What can go wrong building, loading or saving a [`super::SceneDesc`].
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A scene whose data contradicts itself; `what` names the prim and field.
    #[error("invalid scene: {prim}: {what}")]
    Invalid { prim: String, what: String },

    /// Reading or writing a `.reel` file failed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The file is not a `.reel` file, is truncated, or fails its checksum.
    #[error("{}: not a valid .reel file: {why}", path.display())]
    Corrupt { path: PathBuf, why: String },

    /// A `.reel` file from another version of the format.
    #[error(
        "{}: .reel format version {found}, this build reads version {expected}; flatten the shot again",
        path.display()
    )]
    Version {
        path: PathBuf,
        found: u32,
        expected: u32,
    },

    /// A frame specification that does not parse.
    #[error("invalid frame spec '{spec}': {why} (expected e.g. '101:148', '101:148x2' or '1,5,9')")]
    FrameSpec { spec: String, why: String },
}

impl SceneError {
    pub(crate) fn invalid(prim: &str, what: impl Into<String>) -> Self {
        SceneError::Invalid {
            prim: prim.to_string(),
            what: what.into(),
        }
    }
}
