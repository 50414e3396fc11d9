//! Errors of the multi-process transport.

/// What went wrong in the iceoryx2 transport or a stage process.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// An iceoryx2 call failed; `what` names the operation, `detail` is iceoryx2's own error.
    #[error(
        "iceoryx2 {what} failed: {detail}; if a previous run crashed, rerun (its stale resources \
         are cleaned at start-up) or check /dev/shm permissions"
    )]
    Iceoryx { what: String, detail: String },
    /// `/dev/shm` has too little free space for this run's shared-memory segments.
    #[error(
        "/dev/shm has {free_mib} MiB free but this run needs about {need_mib} MiB; enlarge it \
         (docker: --shm-size=256m) or free space (delete stale files under /dev/shm)"
    )]
    ShmTooSmall { free_mib: u64, need_mib: u64 },
    /// The run prefix is not a valid file-name part.
    #[error("invalid run prefix {0:?}: use 1..=32 ASCII letters, digits or '_'")]
    BadPrefix(String),
    /// A peer did not come up in time.
    #[error("timed out after {waited_ms} ms waiting for {what}; check the stage logs on stderr")]
    Timeout { what: String, waited_ms: u64 },
    /// A stage's own computation failed.
    #[error("stage {stage} failed: {detail}")]
    Stage { stage: &'static str, detail: String },
    /// A message did not have the expected content.
    #[error("protocol error: {0}")]
    Protocol(String),
    /// Operating-system call failed.
    #[error("{what}: {source}")]
    Os {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// Shut down by SIGINT/SIGTERM.
    #[error("interrupted by a termination signal")]
    Interrupted,
}

/// Maps an iceoryx2 error (they are all `Debug`) into [`IpcError::Iceoryx`].
pub fn ice<E: std::fmt::Debug>(what: impl Into<String>) -> impl FnOnce(E) -> IpcError {
    let what = what.into();
    move |e| IpcError::Iceoryx {
        what,
        detail: format!("{e:?}"),
    }
}

/// Result alias of this module.
pub type IpcResult<T> = Result<T, IpcError>;
