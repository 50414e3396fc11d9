//! The stage graph as data: `config/graph.toml` names the stages, their roles and the streams
//! each reads and writes. [`Graph::from_toml`] validates it (errors name the stage and the
//! stream) and derives the order the scheduler core calls the stages in each step.

use serde::Deserialize;
use std::sync::OnceLock;
use th_types::StageId;

/// The built-in graph (`config/graph.toml`), used when `[runtime] graph` is empty.
pub const BUILTIN_GRAPH: &str = include_str!("../../../config/graph.toml");

/// The data streams between stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stream {
    Obs,
    Gt,
    Status,
    End,
    Seg,
    Map,
    Goal,
    Marks,
    Override,
    Stats,
    Action,
}

impl Stream {
    pub const ALL: [Stream; 11] = [
        Stream::Obs,
        Stream::Gt,
        Stream::Status,
        Stream::End,
        Stream::Seg,
        Stream::Map,
        Stream::Goal,
        Stream::Marks,
        Stream::Override,
        Stream::Stats,
        Stream::Action,
    ];

    /// The stream's name in the graph file.
    pub fn name(self) -> &'static str {
        match self {
            Stream::Obs => "obs",
            Stream::Gt => "gt",
            Stream::Status => "status",
            Stream::End => "end",
            Stream::Seg => "seg",
            Stream::Map => "map",
            Stream::Goal => "goal",
            Stream::Marks => "marks",
            Stream::Override => "override",
            Stream::Stats => "stats",
            Stream::Action => "action",
        }
    }

    /// The Rust payload type the stream carries.
    pub fn type_name(self) -> &'static str {
        match self {
            Stream::Obs => "Observation",
            Stream::Gt => "GtFrame",
            Stream::Status => "EnvStatus",
            Stream::End => "EpisodeEnd",
            Stream::Seg => "Segmentation",
            Stream::Map => "MapView",
            Stream::Goal => "LongTermGoal",
            Stream::Marks => "FalseTargetMarks",
            Stream::Override => "PlannerOverride",
            Stream::Stats => "PolicyStats",
            Stream::Action => "ActionMsg",
        }
    }

    /// Whether the scheduler itself subscribes (status, summary, counters, action).
    pub fn read_by_scheduler(self) -> bool {
        matches!(
            self,
            Stream::Status | Stream::End | Stream::Stats | Stream::Action
        )
    }

    /// Consumers its QoS has subscriber slots for, besides the spare one for a restart
    /// (`runtime/src/ipc/control.rs`, module `qos`).
    pub fn consumer_slots(self) -> usize {
        use crate::ipc::control::qos;
        let q = match self {
            Stream::Obs => qos::OBS,
            Stream::Gt => qos::GT,
            Stream::Status => qos::ENV_STATUS,
            Stream::End => qos::END,
            Stream::Seg => qos::SEG,
            Stream::Map => qos::MAP,
            Stream::Goal => qos::GOAL,
            Stream::Marks => qos::MARKS,
            Stream::Override => qos::OVERRIDE,
            Stream::Stats => qos::STATS,
            Stream::Action => qos::ACTION,
        };
        q.max_subscribers.saturating_sub(1)
    }

    fn from_name(s: &str) -> Option<Stream> {
        Stream::ALL.into_iter().find(|x| x.name() == s)
    }
}

/// What a stage is to the scheduler core.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The environment: runs last in a step; its outputs are read in the next step.
    World,
    /// A per-frame stage under its budget and overrun policy.
    Frame,
    /// The global policy: waited for in lockstep, asynchronous in realtime.
    Decision,
    /// Produces the action the scheduler sends to the world.
    Actuator,
}

impl Role {
    /// The role each stage adapter is written for.
    pub fn of_adapter(s: StageId) -> Role {
        match s {
            StageId::Environment => Role::World,
            StageId::Perception | StageId::Mapping => Role::Frame,
            StageId::Policy => Role::Decision,
            StageId::Planner => Role::Actuator,
        }
    }
}

/// Streams each stage adapter cannot run without (`runtime/src/stages`): the graph must give it
/// at least these.
pub fn adapter_needs(s: StageId) -> &'static [Stream] {
    use Stream::*;
    match s {
        StageId::Environment => &[],
        StageId::Perception => &[Obs, Gt],
        StageId::Mapping => &[Obs, Seg, Marks],
        StageId::Policy => &[Obs, Gt, Seg, Map],
        StageId::Planner => &[Map, Goal, Override],
    }
}

/// Streams each stage adapter writes on every step.
pub fn adapter_writes(s: StageId) -> &'static [Stream] {
    use Stream::*;
    match s {
        StageId::Environment => &[Obs, Gt, Status, End],
        StageId::Perception => &[Seg],
        StageId::Mapping => &[Map],
        StageId::Policy => &[Goal, Marks, Override, Stats],
        StageId::Planner => &[Action],
    }
}

/// A graph file that cannot run; the message names the stage and the stream.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("graph {origin}: {message} (fix the file; docs/architecture.md describes the fields)")]
    Parse { origin: String, message: String },
    #[error("graph: stage `{stage}`: {message}")]
    Stage { stage: String, message: String },
    #[error("graph: stream `{stream}`: {message}")]
    Stream { stream: String, message: String },
    #[error("graph: {0}")]
    Shape(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GraphFile {
    #[serde(default)]
    stage: Vec<StageDecl>,
    #[serde(default)]
    stream: Vec<StreamDecl>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StageDecl {
    name: String,
    role: Role,
    inputs: Vec<String>,
    outputs: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamDecl {
    name: String,
    #[serde(rename = "type")]
    ty: String,
}

/// One input edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Input {
    pub stream: Stream,
    /// Reads the previous step's sample (`name@prev`).
    pub prev: bool,
}

/// One validated stage.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphStage {
    pub id: StageId,
    pub role: Role,
    pub inputs: Vec<Input>,
    pub outputs: Vec<Stream>,
}

/// A validated stage graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    /// In file order.
    stages: Vec<GraphStage>,
    /// The stages of one step in call order: data-flow order of the non-world stages, the
    /// world last.
    order: Vec<StageId>,
}

impl Graph {
    /// The built-in graph, parsed once.
    pub fn builtin() -> Result<&'static Graph, GraphError> {
        static G: OnceLock<Result<Graph, GraphError>> = OnceLock::new();
        G.get_or_init(|| Graph::from_toml(BUILTIN_GRAPH, "config/graph.toml (built in)"))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Loads `path`, or the built-in graph when it is empty.
    pub fn load(path: &str) -> Result<Graph, GraphError> {
        if path.is_empty() {
            return Graph::builtin().cloned();
        }
        let text = std::fs::read_to_string(path).map_err(|e| GraphError::Parse {
            origin: path.to_string(),
            message: format!("cannot read it: {e}"),
        })?;
        Graph::from_toml(&text, path)
    }

    /// Parses and validates a graph file.
    pub fn from_toml(text: &str, origin: &str) -> Result<Graph, GraphError> {
        let f: GraphFile = toml::from_str(text).map_err(|e| GraphError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let streams = streams(&f.stream)?;
        let mut stages: Vec<GraphStage> = Vec::with_capacity(f.stage.len());
        for d in &f.stage {
            let st = stage(d, &streams)?;
            if stages.iter().any(|s| s.id == st.id) {
                return Err(stage_err(&d.name, "is declared twice"));
            }
            stages.push(st);
        }
        for s in StageId::ALL {
            if !stages.iter().any(|g| g.id == s) {
                return Err(stage_err(
                    s.name(),
                    "is missing: every runner needs all five stages (environment, perception, mapping, \
                     policy, planner)",
                ));
            }
        }
        check_streams(&stages, &streams)?;
        let order = order(&stages)?;
        Ok(Graph { stages, order })
    }

    /// The stages of one step in call order (the world last).
    pub fn order(&self) -> &[StageId] {
        &self.order
    }

    pub fn stage(&self, id: StageId) -> &GraphStage {
        // Validation put every StageId in the graph; the fallback is never taken.
        let i = self.stages.iter().position(|s| s.id == id).unwrap_or(0);
        &self.stages[i]
    }

    pub fn role(&self, id: StageId) -> Role {
        self.stage(id).role
    }

    /// Whether `id` reads `s` (any step).
    pub fn reads(&self, id: StageId, s: Stream) -> bool {
        self.stage(id).inputs.iter().any(|i| i.stream == s)
    }

    /// Whether `id` writes `s`.
    pub fn writes(&self, id: StageId, s: Stream) -> bool {
        self.stage(id).outputs.contains(&s)
    }

    /// The stages that read `s`.
    pub fn consumers(&self, s: Stream) -> impl Iterator<Item = StageId> + '_ {
        self.stages
            .iter()
            .filter(move |g| g.inputs.iter().any(|i| i.stream == s))
            .map(|g| g.id)
    }

    /// A plain-text listing (`trihelper graph`).
    pub fn describe(&self) -> String {
        let mut out = String::new();
        for (n, id) in self.order.iter().enumerate() {
            let g = self.stage(*id);
            let ins: Vec<String> = g
                .inputs
                .iter()
                .map(|i| format!("{}{}", i.stream.name(), if i.prev { "@prev" } else { "" }))
                .collect();
            let outs: Vec<&str> = g.outputs.iter().map(|s| s.name()).collect();
            out.push_str(&format!(
                "{}. {:<12} {:<9} reads [{}] writes [{}]\n",
                n + 1,
                id.name(),
                format!("{:?}", g.role).to_lowercase(),
                ins.join(", "),
                outs.join(", ")
            ));
        }
        out
    }
}

fn stage_err(stage: &str, message: impl Into<String>) -> GraphError {
    GraphError::Stage {
        stage: stage.to_string(),
        message: message.into(),
    }
}

fn stream_err(stream: &str, message: impl Into<String>) -> GraphError {
    GraphError::Stream {
        stream: stream.to_string(),
        message: message.into(),
    }
}

fn streams(decls: &[StreamDecl]) -> Result<Vec<Stream>, GraphError> {
    let mut out = Vec::with_capacity(decls.len());
    for d in decls {
        let s = Stream::from_name(&d.name).ok_or_else(|| {
            let known: Vec<&str> = Stream::ALL.iter().map(|s| s.name()).collect();
            stream_err(
                &d.name,
                format!("names no stream the runtime carries; known: {}", known.join(", ")),
            )
        })?;
        if d.ty != s.type_name() {
            return Err(stream_err(
                &d.name,
                format!("carries {}, not {}", s.type_name(), d.ty),
            ));
        }
        if out.contains(&s) {
            return Err(stream_err(&d.name, "is declared twice"));
        }
        out.push(s);
    }
    Ok(out)
}

fn stage(d: &StageDecl, streams: &[Stream]) -> Result<GraphStage, GraphError> {
    let id = StageId::ALL
        .into_iter()
        .find(|s| s.name() == d.name)
        .ok_or_else(|| {
            stage_err(
                &d.name,
                "names no stage adapter (environment, perception, mapping, policy, planner); a new stage \
             needs an adapter first (docs/architecture.md, \"Adding a stage\")",
            )
        })?;
    if d.role != Role::of_adapter(id) {
        return Err(stage_err(
            &d.name,
            format!(
                "has role {:?}, but its adapter is a {:?} stage",
                d.role,
                Role::of_adapter(id)
            ),
        ));
    }
    let declared = |name: &str| {
        Stream::from_name(name)
            .filter(|s| streams.contains(s))
            .ok_or_else(|| {
                stage_err(
                    &d.name,
                    format!("uses stream `{name}`, which no [[stream]] declares"),
                )
            })
    };
    let mut inputs = Vec::with_capacity(d.inputs.len());
    for raw in &d.inputs {
        let (name, prev) = match raw.split_once('@') {
            Some((n, "prev")) => (n, true),
            Some((_, tail)) => {
                return Err(stage_err(
                    &d.name,
                    format!("input `{raw}`: unknown qualifier `@{tail}` (only `@prev`)"),
                ))
            }
            None => (raw.as_str(), false),
        };
        inputs.push(Input {
            stream: declared(name)?,
            prev,
        });
    }
    let outputs = d
        .outputs
        .iter()
        .map(|n| declared(n))
        .collect::<Result<Vec<_>, _>>()?;
    for need in adapter_needs(id) {
        if !inputs.iter().any(|i| i.stream == *need) {
            return Err(stage_err(
                &d.name,
                format!(
                    "its adapter reads stream `{}`, which the graph does not give it",
                    need.name()
                ),
            ));
        }
    }
    let writes = adapter_writes(id);
    if let Some(s) = outputs.iter().find(|s| !writes.contains(s)) {
        return Err(stage_err(
            &d.name,
            format!("lists output `{}`, which its adapter does not write", s.name()),
        ));
    }
    if let Some(s) = writes.iter().find(|s| !outputs.contains(s)) {
        return Err(stage_err(
            &d.name,
            format!("its adapter writes stream `{}`; list it in outputs", s.name()),
        ));
    }
    Ok(GraphStage {
        id,
        role: d.role,
        inputs,
        outputs,
    })
}

/// One producer per stream, and no more consumers than its QoS has slots for.
fn check_streams(stages: &[GraphStage], streams: &[Stream]) -> Result<(), GraphError> {
    for s in streams {
        let producers: Vec<&str> = stages
            .iter()
            .filter(|g| g.outputs.contains(s))
            .map(|g| g.id.name())
            .collect();
        match producers.len() {
            0 => {
                return Err(stream_err(
                    s.name(),
                    "has no producer: no stage lists it in outputs",
                ))
            }
            1 => {}
            _ => {
                return Err(stream_err(
                    s.name(),
                    format!(
                        "has {} producers ({}); a stream has one",
                        producers.len(),
                        producers.join(", ")
                    ),
                ))
            }
        }
        let consumers = stages
            .iter()
            .filter(|g| g.inputs.iter().any(|i| i.stream == *s))
            .count()
            + s.read_by_scheduler() as usize;
        if consumers > s.consumer_slots() {
            return Err(stream_err(
                s.name(),
                format!(
                    "has {consumers} consumers but its QoS has subscriber slots for {}; raise it in \
                     runtime/src/ipc/control.rs (module qos)",
                    s.consumer_slots()
                ),
            ));
        }
    }
    Ok(())
}

/// Data-flow order of the non-world stages (file order among independent ones), the world last.
/// Inputs from the world, and `@prev` inputs, are the previous step's and order nothing.
fn order(stages: &[GraphStage]) -> Result<Vec<StageId>, GraphError> {
    let worlds: Vec<&GraphStage> = stages.iter().filter(|g| g.role == Role::World).collect();
    let [world] = worlds[..] else {
        return Err(GraphError::Shape(format!(
            "{} stages have role world; exactly one must",
            worlds.len()
        )));
    };
    let producer = |s: Stream| stages.iter().find(|g| g.outputs.contains(&s)).map(|g| g.id);
    let deps = |g: &GraphStage| -> Vec<StageId> {
        g.inputs
            .iter()
            .filter(|i| !i.prev)
            .filter_map(|i| producer(i.stream))
            .filter(|p| *p != world.id && *p != g.id)
            .collect()
    };
    if let Some(g) = stages.iter().find(|g| {
        g.inputs
            .iter()
            .any(|i| !i.prev && producer(i.stream) == Some(g.id))
    }) {
        return Err(stage_err(
            g.id.name(),
            "reads its own output in the same step; mark that input `@prev`",
        ));
    }
    let mut order: Vec<StageId> = Vec::with_capacity(stages.len());
    let mut left: Vec<&GraphStage> = stages.iter().filter(|g| g.role != Role::World).collect();
    while !left.is_empty() {
        let Some(n) = left
            .iter()
            .position(|g| deps(g).iter().all(|d| order.contains(d)))
        else {
            let names: Vec<&str> = left.iter().map(|g| g.id.name()).collect();
            return Err(GraphError::Shape(format!(
                "stages {} cannot be ordered: some of them read each other's outputs in the same \
                 step (a cycle); mark the feedback input `@prev`",
                names.join(", ")
            )));
        };
        order.push(left.remove(n).id);
    }
    order.push(world.id);
    Ok(order)
}

#[cfg(test)]
#[path = "graph_tests.rs"]
mod tests;
