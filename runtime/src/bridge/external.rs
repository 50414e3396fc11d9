//! [`ExternalWorld`]: the environment stage's world when an outside process (a robot driver, a
//! habitat-sim adapter, the replay peer) is the environment. Each `reset` / `step` publishes one
//! [`PeerCommand`] and waits for the [`PeerObservation`] that answers it; everything read from
//! the peer is checked before it reaches the agent (`docs/contract.md`).

use super::checks::{check_into, PeerAnswer};
use super::contract::{
    PeerCommand, PeerObservation, COMMAND_SERVICE, KIND_ACTION, KIND_END, KIND_RESET, OBSERVATION_SERVICE,
};
use crate::config::{AppConfig, ExternalConfig};
use crate::stages::{StageError, WorldBackend};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use th_types::{
    Action, Category, EndAnalysis, EnvError, Environment, EpisodeInfo, EpisodeMetrics, GtFrame, Observation,
    Oracle, Pose, StepInfo,
};

type Svc = ipc_threadsafe::Service;

/// What was wrong with a peer's answer (each one ends the episode, never the run).
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    #[error(
        "no environment peer connected within {waited_ms} ms: start it with the iceoryx2 prefix `{prefix}` \
         (services `{COMMAND_SERVICE}`, `{OBSERVATION_SERVICE}`; bridges/python/README.md), or raise \
         [runtime.external] connect_timeout_ms"
    )]
    NeverConnected { prefix: String, waited_ms: u64 },
    #[error(
        "the environment peer did not answer command {seq} (episode {episode}) within {waited_ms} ms; it may \
         have died (raise [runtime.external] reply_timeout_ms for a slow simulator)"
    )]
    NoAnswer { seq: u64, episode: u64, waited_ms: u64 },
    #[error("the environment peer sent a malformed observation for command {seq}: {what}")]
    Malformed { seq: u64, what: String },
    #[error("iceoryx2: {0}")]
    Ipc(String),
}

/// Counts of what the bridge refused or repaired, for the closing report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PeerCounters {
    /// Answers dropped because they answered an older command.
    pub stale: u64,
    /// Observations refused (wrong size, non-finite pose, unknown goal, ...).
    pub malformed: u64,
    /// Depth pixels read as 0 because they were NaN, infinite or negative.
    pub bad_depth: u64,
    /// Commands the peer never answered in time.
    pub timeouts: u64,
}

struct Ports {
    config: iceoryx2::config::Config,
    // Kept alive for the ports below.
    _node: Node<Svc>,
    commands: Publisher<Svc, PeerCommand, ()>,
    observations: Subscriber<Svc, PeerObservation, ()>,
    command_service: CommandFactory<Svc>,
}

struct Running {
    index: usize,
    key: u64,
    goal: Category,
    steps: u32,
    done: bool,
    metrics: EpisodeMetrics,
    pose: Pose,
    id: String,
}

/// The world behind an external peer.
pub struct ExternalWorld {
    cfg: ExternalConfig,
    camera: th_types::CameraIntrinsics,
    max_steps: u32,
    episodes: usize,
    ports: Option<Ports>,
    seq: u64,
    connected_once: bool,
    running: Option<Running>,
    counters: PeerCounters,
}

fn ice<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> PeerError + '_ {
    move |e| PeerError::Ipc(format!("{what}: {e:?}"))
}

type CommandFactory<S> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, PeerCommand, ()>;
type ObservationFactory<S> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, PeerObservation, ()>;

/// Opens (or creates, whichever side comes first) the contract's two services with the settings
/// of `docs/contract.md` ("Services"); the runtime and the tests' Rust peers both use it.
pub(crate) fn open_services<S: iceoryx2::service::Service>(
    node: &Node<S>,
) -> Result<(CommandFactory<S>, ObservationFactory<S>), PeerError> {
    let name = |s: &str| -> Result<ServiceName, PeerError> { s.try_into().map_err(ice("service name")) };
    let commands = node
        .service_builder(&name(COMMAND_SERVICE)?)
        .publish_subscribe::<PeerCommand>()
        .max_publishers(1)
        .max_subscribers(2)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(ice("open the command service"))?;
    let observations = node
        .service_builder(&name(OBSERVATION_SERVICE)?)
        .publish_subscribe::<PeerObservation>()
        .max_publishers(2)
        .max_subscribers(1)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(ice("open the observation service"))?;
    Ok((commands, observations))
}

impl ExternalWorld {
    /// The world `[runtime.external]` describes; connects lazily at the first reset.
    pub fn new(cfg: &AppConfig) -> Result<ExternalWorld, StageError> {
        cfg.runtime.external.validate().map_err(StageError::World)?;
        Ok(ExternalWorld {
            cfg: cfg.runtime.external.clone(),
            camera: cfg.world.intrinsics(),
            max_steps: cfg.world.max_steps,
            episodes: cfg.world.episodes,
            ports: None,
            seq: 0,
            connected_once: false,
            running: None,
            counters: PeerCounters::default(),
        })
    }

    pub fn counters(&self) -> PeerCounters {
        self.counters
    }

    fn ports(&mut self) -> Result<&mut Ports, PeerError> {
        if self.ports.is_none() {
            let mut config = iceoryx2::config::Config::default();
            config.global.prefix = FileName::new(self.cfg.prefix.as_bytes()).map_err(ice("prefix"))?;
            let node = NodeBuilder::new()
                .config(&config)
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<Svc>()
                .map_err(ice("create node"))?;
            let (command_service, obs_service) = open_services(&node)?;
            let commands = command_service
                .publisher_builder()
                .create()
                .map_err(ice("create the command publisher"))?;
            let observations = obs_service
                .subscriber_builder()
                .create()
                .map_err(ice("create the observation subscriber"))?;
            self.ports = Some(Ports {
                config,
                _node: node,
                commands,
                observations,
                command_service,
            });
        }
        self.ports.as_mut().ok_or(PeerError::Ipc("no ports".into()))
    }

    /// Waits until a peer subscribes to the commands (first contact and after a reconnect).
    fn wait_for_peer(&mut self) -> Result<(), PeerError> {
        let timeout = Duration::from_millis(self.cfg.connect_timeout_ms);
        let prefix = self.cfg.prefix.clone();
        let first = !self.connected_once;
        let ports = self.ports()?;
        let t0 = Instant::now();
        let mut told = false;
        loop {
            // A peer that died keeps its subscriber until its node's resources are removed.
            let _ = Node::<Svc>::list(&ports.config, |state| {
                if let NodeState::Dead(view) = state {
                    let _ = view.try_remove_stale_resources();
                }
                CallbackProgression::Continue
            });
            if ports.command_service.dynamic_config().number_of_subscribers() > 0 {
                break;
            }
            if !told && first {
                eprintln!(
                    "waiting for an environment peer: iceoryx2 prefix `{prefix}`, services `{COMMAND_SERVICE}` \
                     and `{OBSERVATION_SERVICE}` (bridges/python/README.md)"
                );
                told = true;
            }
            if t0.elapsed() > timeout {
                return Err(PeerError::NeverConnected {
                    prefix,
                    waited_ms: timeout.as_millis() as u64,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // The new subscriber's connection is set up on the next send; make it now.
        {
            use iceoryx2::port::update_connections::UpdateConnections;
            let _ = ports.commands.update_connections();
        }
        self.connected_once = true;
        Ok(())
    }

    /// Sends one command and copies the checked answer into `obs`.
    fn exchange(
        &mut self,
        kind: u8,
        index: usize,
        action: Action,
        obs: &mut Observation,
    ) -> Result<PeerAnswer, PeerError> {
        if kind == KIND_RESET {
            self.wait_for_peer()?;
        }
        self.seq += 1;
        let cmd = PeerCommand {
            seq: self.seq,
            episode_index: index as u64,
            kind,
            action: action as u8,
            _pad: [0; 2],
            max_steps: self.max_steps,
            width: self.camera.width,
            height: self.camera.height,
            hfov_deg: self.camera.hfov_deg,
            camera_height_m: self.camera.camera_height_m,
            min_depth_m: self.camera.min_depth_m,
            max_depth_m: self.camera.max_depth_m,
        };
        let seq = self.seq;
        let timeout = Duration::from_millis(self.cfg.reply_timeout_ms);
        let ports = self.ports()?;
        // Answers to earlier (timed-out) commands are stale: drop them first.
        let mut stale = 0;
        while let Some(s) = ports.observations.receive().map_err(ice("receive"))? {
            drop(s);
            stale += 1;
        }
        ports.commands.send_copy(cmd).map_err(ice("send a command"))?;
        let t0 = Instant::now();
        let mut spins = 0u32;
        let answer = loop {
            if let Some(sample) = ports.observations.receive().map_err(ice("receive"))? {
                let p: &PeerObservation = sample.payload();
                if p.seq != seq {
                    stale += 1;
                    continue;
                }
                break check_into(p, &cmd, obs);
            }
            if t0.elapsed() > timeout {
                self.counters.stale += stale;
                self.counters.timeouts += 1;
                return Err(PeerError::NoAnswer {
                    seq,
                    episode: index as u64,
                    waited_ms: timeout.as_millis() as u64,
                });
            }
            // Spin briefly (a simulator answers within a millisecond), then sleep.
            spins += 1;
            if spins < 2000 {
                std::hint::spin_loop();
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(100));
            }
        };
        self.counters.stale += stale;
        match answer {
            Ok(a) => {
                self.counters.bad_depth += a.bad_depth;
                Ok(a)
            }
            Err(what) => {
                self.counters.malformed += 1;
                Err(PeerError::Malformed { seq, what })
            }
        }
    }

    /// Tells the peer the run is over (best effort), and logs what the bridge refused.
    pub fn end_run(&mut self) {
        if self.ports.is_none() {
            return;
        }
        let c = self.counters;
        if c != PeerCounters::default() {
            // Printed, not logged: the default log filter shows errors only, and this is the
            // run's summary of what the peer got wrong.
            eprintln!(
                "environment peer: {} malformed answers, {} unanswered commands, {} stale answers, {} depth \
                 pixels read as 0 (docs/contract.md, checks on every answer)",
                c.malformed, c.timeouts, c.stale, c.bad_depth
            );
        }
        self.seq += 1;
        let cmd = PeerCommand {
            seq: self.seq,
            kind: KIND_END,
            ..PeerCommand::default()
        };
        if let Ok(p) = self.ports() {
            let _ = p.commands.send_copy(cmd);
        }
    }
}

impl Drop for ExternalWorld {
    fn drop(&mut self) {
        self.end_run();
    }
}

fn env_err(e: PeerError) -> EnvError {
    EnvError::Other(e.to_string())
}

impl Environment for ExternalWorld {
    fn num_episodes(&self) -> usize {
        self.episodes
    }

    fn reset(&mut self, index: usize, obs: &mut Observation) -> Result<EpisodeInfo, EnvError> {
        if index >= self.episodes {
            return Err(EnvError::NoSuchEpisode {
                index,
                count: self.episodes,
            });
        }
        self.running = None;
        let a = self
            .exchange(KIND_RESET, index, Action::Stop, obs)
            .map_err(env_err)?;
        let id = a.episode_id.unwrap_or_else(|| format!("external/e{index}"));
        let key = th_world::env::episode_key(&id);
        obs.episode = key;
        let mut metrics = EpisodeMetrics::default();
        if let Some((s, spl, soft, dtg)) = a.metrics {
            (
                metrics.success,
                metrics.spl,
                metrics.soft_spl,
                metrics.dtg,
                metrics.start_dtg,
            ) = (s, spl, soft, dtg, dtg);
        }
        self.running = Some(Running {
            index,
            key,
            goal: a.goal,
            steps: 0,
            done: a.done,
            metrics,
            pose: obs.pose,
            id,
        });
        Ok(EpisodeInfo {
            episode: key,
            goal: a.goal,
            max_steps: self.max_steps,
        })
    }

    fn step(&mut self, action: Action, obs: &mut Observation) -> Result<StepInfo, EnvError> {
        let run = self.running.as_ref().ok_or(EnvError::NotStarted)?;
        if run.done || run.steps >= self.max_steps {
            return Err(EnvError::EpisodeOver);
        }
        let (index, key, goal, last_pose) = (run.index, run.key, run.goal, run.pose);
        let a = self.exchange(KIND_ACTION, index, action, obs).map_err(|e| {
            // A dead peer mid-episode ends this episode; the next reset waits for it again.
            self.running = None;
            env_err(e)
        })?;
        if a.goal != goal {
            self.running = None;
            return Err(env_err(PeerError::Malformed {
                seq: self.seq,
                what: format!("`goal` changed mid-episode from {} to {}", goal.id(), a.goal.id()),
            }));
        }
        obs.episode = key;
        let max_steps = self.max_steps;
        let run = self.running.as_mut().ok_or(EnvError::NotStarted)?;
        run.steps += 1;
        let moved = ((obs.pose.x - last_pose.x).powi(2) + (obs.pose.y - last_pose.y).powi(2)).sqrt();
        run.metrics.path_length += moved;
        run.metrics.steps = run.steps;
        run.metrics.stop_called |= action == Action::Stop;
        if let Some((s, spl, soft, dtg)) = a.metrics {
            (
                run.metrics.success,
                run.metrics.spl,
                run.metrics.soft_spl,
                run.metrics.dtg,
            ) = (s, spl, soft, dtg);
        }
        run.pose = obs.pose;
        run.done = a.done || action == Action::Stop || run.steps >= max_steps;
        obs.step = run.steps;
        Ok(StepInfo {
            done: run.done,
            collided: a.collided,
            steps: run.steps,
        })
    }
}

impl Oracle for ExternalWorld {
    /// The peer sends no ground truth: an all-zero frame.
    fn gt_frame(&self, out: &mut GtFrame) {
        let n = (self.camera.width * self.camera.height) as usize;
        out.width = self.camera.width;
        out.height = self.camera.height;
        out.episode = self.running.as_ref().map_or(0, |r| r.key);
        out.step = self.running.as_ref().map_or(0, |r| r.steps);
        out.instance[..n].fill(0);
        out.class[..n].fill(0);
    }

    /// The peer's metrics (zero when it reports none).
    fn metrics(&self) -> EpisodeMetrics {
        self.running.as_ref().map(|r| r.metrics).unwrap_or_default()
    }

    fn end_analysis(&self) -> EndAnalysis {
        EndAnalysis::default()
    }
}

impl WorldBackend for ExternalWorld {
    fn scene_seed(&self, _index: usize) -> u64 {
        0
    }

    fn episode_id(&self, index: usize) -> String {
        match &self.running {
            Some(r) if r.index == index => r.id.clone(),
            _ => format!("external/e{index}"),
        }
    }

    /// Unknown (the peer reports poses relative to the start only): NaN, as the pictures expect.
    fn agent_position(&self) -> [f32; 2] {
        self.running
            .as_ref()
            .map_or([f32::NAN; 2], |r| [r.pose.x, r.pose.y])
    }
}
