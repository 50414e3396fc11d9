//! The multi-process transport over iceoryx2 zero-copy shared memory: one domain (prefix) per
//! run, typed streams (pub/sub + event pairs) with deliberately sized QoS, and the loop of a
//! stage process.

#[cfg(feature = "dev")]
pub mod bench;
pub mod control;
pub mod domain;
pub mod entry;
pub mod error;
pub mod real;
pub mod stage_io;
pub mod stage_main;
#[cfg(feature = "dev")]
pub mod synthetic;
pub mod topic;

pub use error::{IpcError, IpcResult};
