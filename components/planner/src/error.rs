//! Errors of the local policy. Each message says what to do next.

/// Everything that can go wrong in the planner; none of it panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    #[error("invalid planner config: {0}; fix the [planner] table in config/planner.toml")]
    Config(String),
    #[error("agent pose {x}, {y}, {yaw} is not finite; check the odometry of the environment stage")]
    InvalidPose { x: f32, y: f32, yaw: f32 },
    #[error(
        "agent cell ({row}, {col}) lies outside the map view window; the mapping stage must centre the window on the agent"
    )]
    AgentOutsideWindow { row: i64, col: i64 },
    #[error("map view is malformed: {0}; check the mapping stage's output")]
    BadMapView(String),
    #[error("long-term goal is malformed: {0}; check the global policy stage's output")]
    BadGoal(#[from] th_types::BadEnum),
    #[error("goal cell ({row}, {col}) lies outside the global map {rows}x{cols}; the global policy must pick a goal on the map")]
    GoalOutsideMap {
        row: i32,
        col: i32,
        rows: u32,
        cols: u32,
    },
    #[error("the goal mask has no cell inside the planning window; the global policy must send a non-empty region near the agent")]
    EmptyGoal,
    #[error("grid is {rows}x{cols} but {len} cells were given; pass a row-major buffer of rows*cols cells")]
    GridShape { rows: usize, cols: usize, len: usize },
    #[error(
        "grid {rows}x{cols} is too large or empty (at most {max} cells per side); plan on a smaller window"
    )]
    GridSize { rows: usize, cols: usize, max: usize },
    #[error("source cell ({row}, {col}) is outside the {rows}x{cols} grid; pass cells inside the grid")]
    SourceOutside {
        row: usize,
        col: usize,
        rows: usize,
        cols: usize,
    },
    #[error("no source cell given; the distance field needs at least one cell at distance 0")]
    NoSource,
    #[error("cannot read grid file {path}: {reason}")]
    GridFile { path: String, reason: String },
    #[error("cannot write {path}: {reason}")]
    Output { path: String, reason: String },
    #[error("bad benchmark argument: {0}")]
    BenchArgs(String),
}
