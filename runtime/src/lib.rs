//! TriHelper-RT runtime: message types, transports (iceoryx2 and in-process crossbeam), the
//! scheduler and the supervisor.

pub mod latency;
pub mod record;
