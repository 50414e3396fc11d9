//! [`LocalPlanner`]: the local policy of paper §IV-C-2. Each step it builds the traversible map
//! of a window around the agent, runs FMM from the goal region, and picks an action.

use std::sync::OnceLock;

use ndarray::ArrayView2;
use th_types::{Action, ActionMsg, GoalKind, LongTermGoal, MapView, PlannerStatus, Pose, WINDOW_SIZE};

use crate::action::{heading_action, proximity_cost, short_term_goal, tilt_action};
use crate::collision::CollisionTracker;
use crate::config::PlannerConfig;
use crate::error::PlannerError;
use crate::fmm::{FmmSolver, FmmStats};
use crate::goal::GoalRegion;
use crate::grid::GlobalGrid;
use crate::traversible::{PlanWindow, TraversibleBuilder};

/// Largest global-map side accepted (a per-episode bitmap of side^2 bytes is kept).
const MAX_MAP_SIDE: u32 = 16384;
/// The action written into `out` when `plan` fails: turning in place is always safe.
pub const SAFE_ACTION: Action = Action::TurnLeft;

/// What the last successful plan saw and chose (for logging and visualisation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanInfo {
    pub window: PlanWindow,
    /// Global cell of the short-term goal, if one was chosen.
    pub short_term_goal: Option<(i64, i64)>,
    /// Field value at the agent, cells (+inf = unreachable).
    pub agent_distance_cells: f32,
    pub goal_cells: usize,
    /// The point goal lay outside the window and was moved onto its border.
    pub goal_clamped: bool,
    /// FMM work of this plan; with the early exit, `reachable` counts the cells frozen before
    /// the stop.
    pub fmm: FmmStats,
    /// The distance field of the previous step was reused: same window, goal cells,
    /// traversible map (and agent cell, with the early exit), so no FMM ran.
    pub field_reused: bool,
}

/// What the distance field in the solver was solved for (see [`LocalPlanner::field_reuse`]).
#[derive(Debug, Clone, PartialEq)]
struct SolvedFor {
    win: PlanWindow,
    /// The agent cell the early exit stopped around (`None`: a full solve).
    near: Option<(usize, usize)>,
    goal: Vec<(usize, usize)>,
    stats: FmmStats,
}

/// The local policy: FMM planner, collision map and action selection.
#[derive(Debug, Clone)]
pub struct LocalPlanner {
    cfg: PlannerConfig,
    solver: FmmSolver,
    aux: FmmSolver,
    builder: TraversibleBuilder,
    goal: GoalRegion,
    trav: Vec<u8>,
    aux_trav: Vec<u8>,
    collision_map: GlobalGrid,
    visited: GlobalGrid,
    collision: CollisionTracker,
    replan_count: u32,
    prev_pose: Option<Pose>,
    last_action: Option<Action>,
    episode: Option<u64>,
    info: Option<PlanInfo>,
    /// Stop the plan's FMM once the agent's short-term-goal window is final (default on).
    early_exit: bool,
    /// The last plan's field completed on demand after an early exit (see `last_field`).
    full: OnceLock<FmmSolver>,
    /// The traversible map the field in `solver` was solved over, and the rest of its inputs.
    solved_trav: Vec<u8>,
    solved_for: Option<SolvedFor>,
    /// Plans that ran the FMM / that reused the previous field, since the planner was made.
    solves: u64,
    reuses: u64,
    /// Reuse an unchanged field (default on; off for A/B checks).
    field_reuse: bool,
}

impl LocalPlanner {
    /// A planner with a validated config.
    pub fn new(cfg: PlannerConfig) -> Result<LocalPlanner, PlannerError> {
        cfg.validate()?;
        let order = cfg.order()?;
        Ok(LocalPlanner {
            cfg,
            solver: FmmSolver::new(order),
            aux: FmmSolver::new(order),
            builder: TraversibleBuilder::default(),
            goal: GoalRegion::default(),
            trav: Vec::new(),
            aux_trav: Vec::new(),
            collision_map: GlobalGrid::default(),
            visited: GlobalGrid::default(),
            collision: CollisionTracker::default(),
            replan_count: 0,
            prev_pose: None,
            last_action: None,
            episode: None,
            info: None,
            early_exit: true,
            full: OnceLock::new(),
            solved_trav: Vec::new(),
            solved_for: None,
            solves: 0,
            reuses: 0,
            field_reuse: true,
        })
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// Clears the per-episode state (collision map, visited path, counters). Also done
    /// automatically when the map view's episode id changes.
    pub fn reset(&mut self) {
        self.collision_map.clear();
        self.visited.clear();
        self.collision.reset();
        self.replan_count = 0;
        self.prev_pose = None;
        self.last_action = None;
        self.episode = None;
        self.info = None;
        self.solved_for = None;
    }

    /// (plans that ran the FMM, plans that reused the previous step's distance field) since
    /// the planner was made. A field is reused when the window, the goal cells and the
    /// traversible map are unchanged (and, with the early exit, the agent's cell).
    pub fn field_reuse(&self) -> (u64, u64) {
        (self.solves, self.reuses)
    }

    /// Turns the reuse of an unchanged distance field off or on (default on; the actions are
    /// the same either way, off only costs time).
    pub fn set_field_reuse(&mut self, on: bool) {
        self.field_reuse = on;
        self.solved_for = None;
    }

    /// Tells the planner which action was really executed, when the runtime replaced the planned
    /// one (e.g. a fallback); the collision test of the next step uses it.
    pub fn set_last_action(&mut self, action: Action) {
        self.last_action = Some(action);
    }

    /// Turns the early exit of the per-step FMM on or off (default on). With it, a plan's FMM
    /// stops once every cell within `step_size_cells` of the agent (the short-term-goal ring,
    /// the agent cell for the stop rule) is final, so the chosen action is the same as with a
    /// full solve ([`LocalPlanner::last_field`] still shows the full field, finished on demand).
    pub fn set_early_exit(&mut self, on: bool) {
        self.early_exit = on;
    }

    pub fn replan_count(&self) -> u32 {
        self.replan_count
    }

    /// Collision-map stamps this episode.
    pub fn collisions(&self) -> u32 {
        self.collision.stamps
    }

    /// The per-episode collision map (global-map cells).
    pub fn collision_map(&self) -> &GlobalGrid {
        &self.collision_map
    }

    pub fn last_plan(&self) -> Option<&PlanInfo> {
        self.info.as_ref()
    }

    /// The last plan's distance field over its window, cells (+inf = unreachable). When the
    /// plan's FMM stopped early, the first call finishes a copy of it (the same values as a full
    /// solve), so only callers of this pay for the rest of the window.
    pub fn last_field(&self) -> ArrayView2<'_, f32> {
        if !self.solver.is_partial() {
            return self.solver.field();
        }
        self.full
            .get_or_init(|| {
                let mut s = self.solver.clone();
                s.resume();
                s
            })
            .field()
    }

    /// The last plan's traversible map (1 = traversible), row-major over its window.
    pub fn last_traversible(&self) -> &[u8] {
        &self.trav
    }

    /// Geodesic distances (cells) from `sources` over any `rows x cols` traversible grid
    /// (row-major, nonzero = traversible), e.g. from the agent for frontier costs. Uses its own
    /// buffers, so the last plan's field stays readable.
    pub fn distance_field_from(
        &mut self,
        rows: usize,
        cols: usize,
        traversible: &[u8],
        sources: &[(usize, usize)],
    ) -> Result<&[f32], PlannerError> {
        self.aux.solve(rows, cols, traversible, sources.iter().copied())?;
        Ok(self.aux.distances())
    }

    /// Geodesic distances (cells) from the agent over the whole map view window, with the same
    /// traversible rules as the plan (collision map and visited path included). The result is
    /// `view.size x view.size`, window cell (0, 0) = global `(origin_row, origin_col)`.
    pub fn agent_distance_field(&mut self, view: &MapView) -> Result<ArrayView2<'_, f32>, PlannerError> {
        check_view(view)?;
        let (row_f, col_f) = agent_cell_f(view)?;
        let win = PlanWindow::whole(view);
        let agent = win.to_local(row_f.floor() as i64, col_f.floor() as i64).ok_or(
            PlannerError::AgentOutsideWindow {
                row: row_f.floor() as i64,
                col: col_f.floor() as i64,
            },
        )?;
        self.ensure_maps(view);
        let mut trav = std::mem::take(&mut self.aux_trav);
        self.builder.build(
            view,
            &win,
            &self.collision_map,
            &self.visited,
            Some(agent),
            &self.cfg,
            &mut trav,
        );
        let res = self.aux.solve(win.rows, win.cols, &trav, [agent]);
        self.aux_trav = trav;
        res?;
        Ok(self.aux.field())
    }

    /// Plans one step: writes the action and status into `out`.
    ///
    /// On an error `out` still holds a safe action ([`SAFE_ACTION`], `no_path = 1`) that the
    /// runtime may execute; the error says what was wrong with the input.
    pub fn plan(
        &mut self,
        view: &MapView,
        goal: &LongTermGoal,
        out: &mut ActionMsg,
    ) -> Result<(), PlannerError> {
        out.episode = view.episode;
        out.step = view.step;
        out.fallback = 0;
        match self.plan_inner(view, goal, out) {
            Ok(()) => Ok(()),
            Err(e) => {
                out.action = SAFE_ACTION as u8;
                out.status.no_path = 1;
                out.status.reached = 0;
                out.status.replan_count = self.replan_count;
                out.status.collisions = self.collision.stamps;
                out.status.goal_distance_m = f32::INFINITY;
                self.last_action = Some(SAFE_ACTION);
                Err(e)
            }
        }
    }

    fn plan_inner(
        &mut self,
        view: &MapView,
        goal: &LongTermGoal,
        out: &mut ActionMsg,
    ) -> Result<(), PlannerError> {
        check_view(view)?;
        if self.episode != Some(view.episode) {
            self.reset();
            self.episode = Some(view.episode);
        }
        let pose = view.agent;
        let (row_f, col_f) = agent_cell_f(view)?;
        self.ensure_maps(view);
        self.track_motion(view, &pose);
        let (arow, acol) = (row_f.floor() as i64, col_f.floor() as i64);
        let full = PlanWindow::whole(view);
        if full.to_local(arow, acol).is_none() {
            return Err(PlannerError::AgentOutsideWindow { row: arow, col: acol });
        }
        let win = PlanWindow::around(view, arow, acol, self.cfg.window_size as usize);
        let agent = win.to_local(arow, acol);
        let kind = goal.kind()?;
        let mut status = PlannerStatus {
            replan_count: self.replan_count,
            collisions: self.collision.stamps,
            goal_distance_m: f32::INFINITY,
            ..PlannerStatus::default()
        };
        let action = if kind == GoalKind::None {
            // No goal yet: turn in place to look around.
            self.info = None;
            Action::TurnLeft
        } else {
            self.goal.build(goal, &view.geometry, &win, &self.cfg)?;
            self.builder.build(
                view,
                &win,
                &self.collision_map,
                &self.visited,
                agent,
                &self.cfg,
                &mut self.trav,
            );
            let near = agent.filter(|_| self.early_exit);
            let same = self.field_reuse
                && self.solved_for.as_ref().is_some_and(|s| {
                    s.win == win
                        && s.near == near
                        && s.goal == self.goal.cells
                        && self.solved_trav == self.trav
                });
            let stats = if same {
                self.reuses += 1;
                self.solved_for.as_ref().map(|s| s.stats).unwrap_or_default()
            } else {
                self.solved_for = None;
                self.full = OnceLock::new();
                let sources = self.goal.cells.iter().copied();
                let stats = match near {
                    Some(a) => {
                        let radius = self.cfg.step_size_cells as usize;
                        self.solver
                            .solve_near(win.rows, win.cols, &self.trav, sources, a, radius)?
                    }
                    None => self.solver.solve(win.rows, win.cols, &self.trav, sources)?,
                };
                self.solves += 1;
                self.solved_trav.clone_from(&self.trav);
                self.solved_for = Some(SolvedFor {
                    win,
                    near,
                    goal: self.goal.cells.clone(),
                    stats,
                });
                stats
            };
            let a = self.choose(view, &win, kind, (row_f, col_f), &pose, stats, &mut status);
            if let Some(i) = self.info.as_mut() {
                i.field_reused = same;
            }
            a
        };
        status.replan_count = self.replan_count;
        status.collisions = self.collision.stamps;
        out.action = action as u8;
        out.status = status;
        self.last_action = Some(action);
        Ok(())
    }

    /// Stop rule, short-term goal, tilt and heading rules; updates the replan counter.
    #[allow(clippy::too_many_arguments)]
    fn choose(
        &mut self,
        view: &MapView,
        win: &PlanWindow,
        kind: GoalKind,
        cell_f: (f32, f32),
        pose: &Pose,
        stats: FmmStats,
        status: &mut PlannerStatus,
    ) -> Action {
        let cfg = &self.cfg;
        let pos = (cell_f.0 - win.row0 as f32, cell_f.1 - win.col0 as f32);
        let (ar, ac) = (pos.0.floor() as usize, pos.1.floor() as usize);
        let field = self.solver.distances();
        let agent_d = self.solver.at(ar, ac);
        status.goal_distance_m = agent_d * view.geometry.resolution_m;
        let reached = agent_d < cfg.reach_cells;
        let trav = &self.trav;
        let goal = &self.goal;
        let cost = |r: usize, c: usize| -> f32 {
            if !cfg.proximity_cost || goal.contains(win, r, c) {
                0.0
            } else {
                cfg.proximity_weight
                    * proximity_cost(trav, win.rows, win.cols, r, c, cfg.proximity_radius_cells)
            }
        };
        let stg = short_term_goal(field, win.rows, win.cols, pos, &cost, cfg);
        let descent = stg.is_some_and(|s| s.descent);
        let no_path = !agent_d.is_finite() || !descent;
        if reached {
            // At the goal the field has no descent by construction: not a replan.
            self.replan_count = 0;
        } else if no_path {
            self.replan_count += 1;
        } else {
            self.replan_count = 0;
        }
        status.no_path = (no_path && !reached) as u8;
        status.reached = reached as u8;
        self.info = Some(PlanInfo {
            window: *win,
            short_term_goal: stg.map(|s| (win.row0 + s.row as i64, win.col0 + s.col as i64)),
            agent_distance_cells: agent_d,
            goal_cells: self.goal.cells.len(),
            goal_clamped: self.goal.clamped,
            fmm: stats,
            field_reused: false,
        });
        if reached && kind.stops_on_arrival() {
            return Action::Stop;
        }
        if self.replan_count > cfg.replan_limit {
            // Forced STOP (released L3MVN `agents/sem_exp.py`: replan_count > 26 L3MVN / 50 TriHelper).
            return Action::Stop;
        }
        let target = match stg {
            Some(s) if s.descent => (s.row as f32 + 0.5, s.col as f32 + 0.5),
            // No descent (or nothing reachable around): turn in place and look for a way.
            _ => return Action::TurnLeft,
        };
        if let Some(tilt) = tilt_action(view, cell_f, pose.yaw, cfg) {
            return tilt;
        }
        heading_action(pos, pose.yaw, target, cfg)
    }

    fn ensure_maps(&mut self, view: &MapView) {
        let g = &view.geometry;
        self.collision_map.ensure(g.rows as usize, g.cols as usize);
        self.visited.ensure(g.rows as usize, g.cols as usize);
    }

    /// Collision test of the last FORWARD and the visited path from the last pose to this one.
    fn track_motion(&mut self, view: &MapView, pose: &Pose) {
        let g = view.geometry;
        let half = (self.cfg.visited_line_half_width + self.cfg.visited_dilation_cells) as i64;
        let (r1, c1) = g.to_cell_f(pose.x, pose.y);
        let (r0, c0) = match self.prev_pose {
            Some(prev) => {
                if self.last_action == Some(Action::MoveForward) {
                    self.collision
                        .check(&prev, pose, &g, &mut self.collision_map, &self.cfg);
                }
                g.to_cell_f(prev.x, prev.y)
            }
            None => (r1, c1),
        };
        let n = self.cfg.visited_line_samples.max(1);
        for k in 0..n {
            let t = if n == 1 { 1.0 } else { k as f32 / (n - 1) as f32 };
            let (r, c) = (
                (r0 + t * (r1 - r0)).floor() as i64,
                (c0 + t * (c1 - c0)).floor() as i64,
            );
            for dr in -half..=half {
                for dc in -half..=half {
                    self.visited.set(r + dr, c + dc);
                }
            }
        }
        self.prev_pose = Some(*pose);
    }
}

/// Continuous global cell (row, col) of the agent, or an error for a non-finite pose.
fn agent_cell_f(view: &MapView) -> Result<(f32, f32), PlannerError> {
    let p = view.agent;
    if !p.is_finite() {
        return Err(PlannerError::InvalidPose {
            x: p.x,
            y: p.y,
            yaw: p.yaw,
        });
    }
    let (r, c) = view.geometry.to_cell_f(p.x, p.y);
    if !r.is_finite() || !c.is_finite() {
        return Err(PlannerError::InvalidPose {
            x: p.x,
            y: p.y,
            yaw: p.yaw,
        });
    }
    Ok((r, c))
}

fn check_view(view: &MapView) -> Result<(), PlannerError> {
    let g = &view.geometry;
    if view.size == 0 || view.size as usize > WINDOW_SIZE {
        return Err(PlannerError::BadMapView(format!(
            "window size {} is outside 1..={WINDOW_SIZE}",
            view.size
        )));
    }
    if !(g.resolution_m.is_finite() && g.resolution_m > 0.0) {
        return Err(PlannerError::BadMapView(format!(
            "resolution {} m is not positive",
            g.resolution_m
        )));
    }
    if g.rows == 0 || g.cols == 0 || g.rows > MAX_MAP_SIDE || g.cols > MAX_MAP_SIDE {
        return Err(PlannerError::BadMapView(format!(
            "global map {}x{} is empty or over {MAX_MAP_SIDE} cells per side",
            g.rows, g.cols
        )));
    }
    Ok(())
}

#[cfg(test)]
#[path = "planner_tests.rs"]
mod tests;
