//! TriHelper-RT runtime: message types, transports (iceoryx2 and in-process crossbeam), the
//! scheduler and the supervisor.
//!
//! Test and benchmark scaffolding is behind the feature `dev` (off by default; the `trihelper`
//! binary turns it on): the box test world `box_world`, the synthetic stages `ipc::synthetic`,
//! the test configs `testing` and the hand-off benchmark `ipc::bench`. Without it, a config
//! that asks for one of them fails with a typed error that names the feature.

// The unit tests run on the box world (`testing::tiny_config`) with or without the feature.
#[cfg(any(test, feature = "dev"))]
pub mod box_world;
pub mod bridge;
pub mod config;
pub mod episode;
pub mod inproc;
pub mod ipc;
pub mod latency;
pub mod messages;
pub mod miss_watch;
#[cfg(test)]
mod random_bytes_tests;
pub mod record;
pub mod recording;
pub mod schedule;
pub mod stages;
pub mod supervisor;
#[cfg(any(test, feature = "dev"))]
pub mod testing;
