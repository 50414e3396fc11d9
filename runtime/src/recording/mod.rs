//! Recording and replay in MCAP: every message that crosses a stage boundary, with episode, step,
//! stage and monotonic timestamps, one channel per stream; the camera, depth and map as
//! Foxglove `RawImage`s. See `docs/recording.md`.

pub mod compare;
pub mod error;
pub mod fields;
pub mod foxglove;
pub mod layout;
pub mod reader;
pub mod recorder;
pub mod replay_env;
pub mod writer;

pub use compare::{compare_logs, Comparison, Divergence};
pub use error::LogError;
pub use layout::Topic;
pub use reader::{scan, LogIndex, LogMsg, LogReader, LoggedEpisode};
pub use recorder::Recorder;
pub use writer::{LogCompression, LogSummary, RecordOptions, RunInfo};

#[cfg(test)]
mod logged_tests;
#[cfg(test)]
mod tests;
