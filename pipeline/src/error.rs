//! The error classes of a job, each with its exit code, kept apart from the first failure up to
//! `main` (and the Python module, which raises one exception class per kind).
//!
//! | class | exit | what |
//! |---|---|---|
//! | [`ReelError::Usage`] | 2 | a flag or job field is wrong (clap's own usage errors exit 2 too) |
//! | [`ReelError::Input`] | 3 | the shot: USD parse or composition error, missing asset, no camera |
//! | [`ReelError::Render`] | 4 | the render itself failed: writing a frame, the embedded Python |
//! | [`ReelError::Interrupted`] | 130 | SIGINT/SIGTERM (or the daemon that started it went away) |
//!
//! Messages keep what the library errors say (file, prim path, time code, option); context is
//! added with [`Classify`] on the way up.

use usd_bridge::BridgeError;

/// A failed job, by cause.
#[derive(Debug, thiserror::Error)]
pub enum ReelError {
    /// A wrong flag or job-file field; the message names it and says what is accepted.
    #[error("{0}")]
    Usage(String),
    /// The shot cannot be rendered as it is: what to fix in it.
    #[error("{}", crate::error_message(.0))]
    Input(anyhow::Error),
    /// The render failed for a reason outside the shot.
    #[error("{}", crate::error_message(.0))]
    Render(anyhow::Error),
    /// Stopped by a signal before it finished; nothing partial was written.
    #[error(
        "interrupted; frames finished before the signal are complete, nothing partial was written"
    )]
    Interrupted,
}

/// The error class names the daemon's store, status JSON and the Python exceptions use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ErrorKind {
    Usage,
    Input,
    Render,
    Interrupted,
}

impl ErrorKind {
    /// The process exit code of this class.
    pub fn exit_code(self) -> u8 {
        match self {
            ErrorKind::Usage => 2,
            ErrorKind::Input => 3,
            ErrorKind::Render => 4,
            ErrorKind::Interrupted => 130,
        }
    }

    /// The class of a child `reel` process's exit code (`None`: success or not one of ours).
    pub fn from_exit_code(code: i32) -> Option<Self> {
        match code {
            2 => Some(ErrorKind::Usage),
            3 => Some(ErrorKind::Input),
            4 => Some(ErrorKind::Render),
            130 => Some(ErrorKind::Interrupted),
            _ => None,
        }
    }
}

impl ReelError {
    pub fn kind(&self) -> ErrorKind {
        match self {
            ReelError::Usage(_) => ErrorKind::Usage,
            ReelError::Input(_) => ErrorKind::Input,
            ReelError::Render(_) => ErrorKind::Render,
            ReelError::Interrupted => ErrorKind::Interrupted,
        }
    }

    pub fn exit_code(&self) -> u8 {
        self.kind().exit_code()
    }

    /// A usage error from anything printable.
    pub fn usage(message: impl std::fmt::Display) -> Self {
        ReelError::Usage(message.to_string())
    }

    /// An input error with a message.
    pub fn input(message: impl std::fmt::Display) -> Self {
        ReelError::Input(anyhow::anyhow!("{message}"))
    }

    /// The same error with `context` in front of its message (the class is kept).
    pub fn context(self, context: impl std::fmt::Display) -> Self {
        match self {
            ReelError::Usage(m) => ReelError::Usage(format!("{context}: {m}")),
            ReelError::Input(e) => ReelError::Input(e.context(context.to_string())),
            ReelError::Render(e) => ReelError::Render(e.context(context.to_string())),
            ReelError::Interrupted => ReelError::Interrupted,
        }
    }
}

/// The bridge's errors by cause: the user's file is input; a missing usd-core, an interpreter
/// that cannot start or a bridge bug is a failure of the node, not of the shot.
impl From<BridgeError> for ReelError {
    fn from(e: BridgeError) -> Self {
        match e {
            BridgeError::Input(_) | BridgeError::Scene(_) => ReelError::Input(e.into()),
            BridgeError::UsdMissing { .. } | BridgeError::Startup(_) | BridgeError::Internal(_) => {
                ReelError::Render(e.into())
            }
        }
    }
}

/// Puts a library error into a class, with context: `.input("reading x")?`.
pub trait Classify<T> {
    fn input_err(self, context: impl std::fmt::Display) -> Result<T, ReelError>;
    fn render_err(self, context: impl std::fmt::Display) -> Result<T, ReelError>;
}

impl<T, E: Into<anyhow::Error>> Classify<T> for Result<T, E> {
    fn input_err(self, context: impl std::fmt::Display) -> Result<T, ReelError> {
        self.map_err(|e| ReelError::Input(e.into().context(context.to_string())))
    }
    fn render_err(self, context: impl std::fmt::Display) -> Result<T, ReelError> {
        self.map_err(|e| ReelError::Render(e.into().context(context.to_string())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_has_its_documented_exit_code() {
        for (e, code) in [
            (ReelError::usage("--res 0 0"), 2),
            (ReelError::input("no camera"), 3),
            (ReelError::Render(anyhow::anyhow!("disk full")), 4),
            (ReelError::Interrupted, 130),
        ] {
            assert_eq!(e.exit_code(), code);
            assert_eq!(ErrorKind::from_exit_code(code.into()), Some(e.kind()));
        }
        assert_eq!(ErrorKind::from_exit_code(1), None);
    }

    #[test]
    fn bridge_errors_keep_their_cause_and_context_keeps_the_class() {
        let e: ReelError = BridgeError::Input("shot.usda: no camera".into()).into();
        assert_eq!(e.kind(), ErrorKind::Input);
        let e = e.context("job 3");
        assert_eq!(e.kind(), ErrorKind::Input);
        assert_eq!(e.to_string(), "job 3: shot.usda: no camera");
        let e: ReelError = BridgeError::Startup("no python".into()).into();
        assert_eq!(e.kind(), ErrorKind::Render);
    }
}
