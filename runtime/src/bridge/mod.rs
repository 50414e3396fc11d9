//! Hardware-in-the-loop bridge: an outside process is the environment (`[runtime] world_backend
//! = "external"`, `--env external`). The contract it speaks is [`contract`]; the world the
//! environment stage drives in its place is [`external::ExternalWorld`].

mod checks;
pub mod contract;
pub mod external;

pub use contract::{contract_json, layouts, PeerCommand, PeerObservation, CONTRACT_VERSION};
pub use external::{ExternalWorld, PeerCounters, PeerError};
#[cfg(test)]
mod random_bytes_tests;
#[cfg(test)]
mod tests;
