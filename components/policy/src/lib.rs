//! Global policy of TriHelper-RT (paper §III-B-3, §IV-C): language-model frontier scoring (F_LLM),
//! the Collision, Exploration and Detection Helpers, and the baselines (random, FBE, L3MVN) and
//! ablations, one config switch each.
//!
//! The policy reads only perception and mapping outputs ([`th_types::MapView`],
//! [`th_types::Segmentation`], the planner's status). Ground truth enters only through the named
//! sensor model [`SimulatedVlm`].
//!
//! Per step the runtime calls [`GlobalPolicy::step`] with a [`StepInput`] and a
//! `&mut LongTermGoal`; it publishes the goal when [`StepDecision::new_goal`] is true, applies
//! [`StepDecision::action_override`] to the planner's action, and forwards
//! [`StepDecision::false_target`] to the mapping stage.

pub mod active_look;
pub mod answer_cache;
pub mod collision;
pub mod config;
pub mod detection;
pub mod endpoint;
pub mod error;
pub mod exploration;
pub mod factory;
pub mod frontier_select;
pub mod fusion;
pub mod fusion_config;
mod goal_state;
pub(crate) mod http;
pub mod http_vlm;
pub mod miss_model;
pub mod policy;
pub mod prior_build;
pub mod regions;
pub mod scorer;
pub mod stats;
pub mod verifier;
pub mod view_geometry;

pub use answer_cache::{AnswerCache, CacheMode, CallLog, CallRecord};
pub use collision::{gmax_goal, navigable_gmax, CollisionEvent, CollisionHelper};
pub use config::{Method, PolicyConfig};
pub use detection::{DetectionHelper, FalseTargetMark, TargetGoal};
pub use endpoint::{Endpoint, EndpointCounters, EndpointFailure, EndpointSettings, EndpointSetupError};
pub use error::{PolicyError, ScorerError, VerifierError};
pub use exploration::ExplorationHelper;
pub use fusion::{FusionConfig, ObjectState, TargetFusion, TargetObject};
pub use http_vlm::HttpVlm;
pub use policy::{GlobalPolicy, StepDecision, StepInput};
pub use prior_build::{build_prior_table, write_prior_table};
#[cfg(feature = "minilm")]
pub use scorer::MiniLmScorer;
pub use scorer::{FrontierScorer, HttpLlmScorer, PriorTable, PriorTableScorer};
pub use stats::HelperStats;
pub use verifier::{NoVerifier, SensorFrame, SimVlmRates, SimulatedVlm, Verdict, Verifier, VerifyRequest};
