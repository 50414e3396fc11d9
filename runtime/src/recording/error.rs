//! Errors of recording and reading logs; each says which file and what to do.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Corrupt(String),
    #[error(
        "{path} is not a TriHelper-RT recording ({why}); record one with `trihelper run --record FILE.mcap` \
         or `trihelper eval --record FILE.mcap`"
    )]
    Foreign { path: PathBuf, why: String },
    #[error(
        "{path} was recorded with another message version: channel {topic} holds {theirs}, this build \
         reads {ours}; replay it with the trihelper build that recorded it ({build})"
    )]
    Version {
        path: PathBuf,
        topic: String,
        theirs: String,
        ours: String,
        build: String,
    },
    #[error(
        "{path}: the recording has no {what}; it cannot be replayed (record all streams, or at least {need})"
    )]
    Missing {
        path: PathBuf,
        what: String,
        need: &'static str,
    },
    #[error("MCAP {path}: {source}")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("bad recording option: {0}")]
    Options(String),
}
