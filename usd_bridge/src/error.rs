//! Errors of the bridge.

use renderer::SceneError;

/// What can go wrong flattening a stage.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A problem with the user's file or options; the message names the file, prim or option
    /// (USD's own composition messages are passed on verbatim).
    #[error("{0}")]
    Input(String),

    /// usd-core (`pxr`) cannot be imported by the embedded interpreter.
    #[error(
        "usd-core (the 'pxr' Python package) is not available to Reel's embedded Python: {detail}\n\
         Install it into the project environment with `pipeline/bootstrap.sh true` \
         (creates .venv with usd-core), or point REEL_VENV at a virtual environment of the same \
         Python version that has it (`python3 -m venv VENV && VENV/bin/pip install usd-core numpy`)."
    )]
    UsdMissing { detail: String },

    /// The embedded interpreter could not be started or set up (usd-core missing, say); the
    /// message is the first failure's, repeated for every later call in the process.
    #[error("{0}")]
    Startup(String),

    /// An unexpected failure inside the bridge's Python code: a bug, reported with its traceback.
    #[error("internal error in the USD bridge (please report it): {0}")]
    Internal(String),

    /// The flattened scene failed validation.
    #[error(transparent)]
    Scene(#[from] SceneError),
}
