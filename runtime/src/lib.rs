//! TriHelper-RT runtime: message types, transports (iceoryx2 and in-process crossbeam), the
//! scheduler and the supervisor.

pub mod box_world;
pub mod bridge;
pub mod config;
pub mod episode;
pub mod inproc;
pub mod ipc;
pub mod latency;
pub mod messages;
#[cfg(test)]
mod random_bytes_tests;
pub mod record;
pub mod recording;
pub mod stages;
pub mod supervisor;
pub mod testing;
