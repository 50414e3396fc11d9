//! The global policy (paper §IV-C-1): picks the long-term goal each step from the map, the
//! planner's status and this frame's segmentation, with the three helpers as configured.
//!
//! Order of precedence in one step:
//! 1. Collision Helper: a collision state (blocked forward / no path) sets the G_max centroid
//!    goal, kept `collision_hold_steps` steps or until reached (also on the approach to a
//!    target: "continue to use the collision helper in this period"). The untrap variant emits an
//!    action override instead or as well.
//! 2. Target: the Detection Helper's verified target, or after `detection_threshold` steps the
//!    false target; without the helper, any target in the map (L3MVN).
//! 3. Frontier goal, re-evaluated every `num_local_steps` steps and on events (the LLM waking,
//!    a collision hold ending, a target lost): F_LLM (or the baseline rule); the Exploration
//!    Helper may put the LLM to sleep and explore freely instead.

use crate::active_look::{ActiveLook, LookDecision};
use crate::collision::{gmax_goal, CollisionHelper};
use crate::config::{
    CollisionMode, DormantReference, FreeExploreRule, FrontierRule, NoFrontierRule, PolicyConfig, RandomMode,
};
use crate::detection::{plain_target, DetectionHelper, DetectionInput, FalseTargetMark, TargetGoal};
use crate::error::PolicyError;
use crate::exploration::ExplorationHelper;
use crate::factory::{build_scorer, build_verifier, BoxedScorer, BoxedVerifier};
use crate::frontier_select::{best_cost_utility, language_scores, nearest, select_language};
use crate::goal_state::{cell_dist, check_map, write_point, write_region, Current};
use crate::regions::Region;
use crate::scorer::PriorTableScorer;
use crate::stats::HelperStats;
use crate::verifier::SensorFrame;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use th_types::{Action, Category, GoalKind, LongTermGoal, MapView, PlannerStatus, Segmentation};

/// Everything the policy reads in one step (perception and mapping outputs only; `frame.gt` is
/// passed through to the simulated VLM sensor model and never read by the policy).
#[derive(Clone, Copy)]
pub struct StepInput<'a> {
    /// Episode step of this decision (0 = first).
    pub step: u32,
    /// The mapping stage's view after integrating this step's frame.
    pub map: &'a MapView,
    /// The action executed at the previous step (from its `ActionMsg`); `None` at step 0.
    pub last_action: Option<Action>,
    /// The planner's status from the previous step's `ActionMsg`.
    pub planner: PlannerStatus,
    /// This frame's segmentation (detections of the target trigger the Detection Helper).
    pub seg: Option<&'a Segmentation>,
    /// Frames for the verifier.
    pub frame: SensorFrame<'a>,
}

/// What the runtime must do besides publishing the goal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepDecision {
    /// A new long-term goal was written into the caller's `LongTermGoal`.
    pub new_goal: bool,
    /// Replace the planner's action this step with this one (untrap routine, random actions).
    pub action_override: Option<Action>,
    /// Forward to the mapping stage: move these cells to the false-target channel.
    pub false_target: Option<FalseTargetMark>,
}

/// TriHelper's dynamic global policy and its baselines.
pub struct GlobalPolicy {
    cfg: PolicyConfig,
    scorer: BoxedScorer,
    fallback: Option<PriorTableScorer>,
    verifier: BoxedVerifier,
    collision: CollisionHelper,
    exploration: ExplorationHelper,
    detection: DetectionHelper,
    look: ActiveLook,
    target: Category,
    episode: u64,
    rng: ChaCha8Rng,
    stats: HelperStats,
    current: Option<Current>,
    next_eval: u32,
    hold_until: Option<u32>,
}

impl GlobalPolicy {
    /// Builds the policy with the configured scorer (table from `prior_table_path`) and verifier.
    pub fn new(cfg: PolicyConfig) -> Result<Self, PolicyError> {
        cfg.validate()?;
        let (scorer, fallback) = build_scorer(&cfg)?;
        let verifier = build_verifier(&cfg, cfg.seed)?;
        Self::with_parts(cfg, scorer, fallback, verifier)
    }

    /// Builds the policy from explicit parts (tests, custom scorers).
    pub fn with_parts(
        cfg: PolicyConfig,
        scorer: BoxedScorer,
        fallback: Option<PriorTableScorer>,
        verifier: BoxedVerifier,
    ) -> Result<Self, PolicyError> {
        let mut cfg = cfg;
        cfg.validate()?;
        cfg.target_fusion
            .load_miss_model()
            .map_err(|e| PolicyError::Config(e.to_string()))?;
        Ok(GlobalPolicy {
            collision: CollisionHelper::new(&cfg),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            scorer,
            fallback,
            verifier,
            exploration: ExplorationHelper::default(),
            detection: DetectionHelper::default(),
            look: ActiveLook::default(),
            target: Category::Chair,
            episode: 0,
            stats: HelperStats::default(),
            current: None,
            next_eval: 0,
            hold_until: None,
        })
    }

    /// Starts an episode with goal category `goal`; clears all helper state and counters.
    pub fn reset(&mut self, goal: Category, episode: u64) {
        self.target = goal;
        self.episode = episode;
        let seed = self.cfg.seed ^ episode.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.verifier.reset_episode(seed);
        self.scorer.reset_episode();
        self.collision.reset();
        self.exploration.reset();
        self.detection.reset();
        self.look.reset();
        self.stats = HelperStats::default();
        self.current = None;
        self.next_eval = 0;
        self.hold_until = None;
    }

    pub fn config(&self) -> &PolicyConfig {
        &self.cfg
    }

    /// This episode's helper counters.
    pub fn stats(&self) -> &HelperStats {
        &self.stats
    }

    /// This episode's counters by name: the helper counters, then the remote endpoints'
    /// (`llm_*` for the scorer, `vlm_*` for the verifier) when they are in use.
    pub fn counters(&self) -> std::collections::BTreeMap<String, u64> {
        let mut c = self.stats.counters();
        let endpoints = [
            ("llm", self.scorer.endpoint_counters()),
            ("vlm", self.verifier.endpoint_counters()),
        ];
        for (prefix, counters) in endpoints {
            if let Some(ec) = counters {
                c.extend(ec.named(prefix));
            }
        }
        c
    }

    /// Whether the Exploration Helper has the LLM asleep at `step`.
    pub fn llm_asleep(&self, step: u32) -> bool {
        self.exploration.is_asleep(step)
    }

    /// One policy step; writes a new goal into `goal` when `new_goal` is returned true.
    pub fn step(
        &mut self,
        inp: &StepInput<'_>,
        goal: &mut LongTermGoal,
    ) -> Result<StepDecision, PolicyError> {
        check_map(inp.map)?;
        let (map, step, cfg) = (inp.map, inp.step, self.cfg.clone());
        let mut out = StepDecision::default();

        // 0. Random-walk baseline (paper Table I "Randomly"): uniformly random motion actions,
        // blind to detections, so it never approaches a target nor calls STOP on purpose.
        if cfg.frontier_rule() == FrontierRule::Random && cfg.random_mode == RandomMode::Actions {
            const A: [Action; 3] = [Action::MoveForward, Action::TurnLeft, Action::TurnRight];
            out.action_override = Some(A[self.rng.gen_range(0..3)]);
            if self.current.is_none() {
                out.new_goal = self.write_point(goal, step, GoalKind::None, map.agent_row, map.agent_col);
            }
            return Ok(out);
        }

        // 1. Collision state (paper §IV-C-1).
        let has_goal = self.current.as_ref().is_some_and(|c| c.kind != GoalKind::None);
        let ev = self
            .collision
            .observe(map.agent, inp.last_action, inp.planner.no_path != 0, has_goal);
        if cfg.collision_helper && ev.fired {
            self.stats.collision_states += 1;
            self.stats.no_path_events += ev.no_path as u64;
        }
        if cfg.collision_helper && cfg.collision_mode != CollisionMode::Centroid {
            out.action_override = self.collision.untrap_action(inp.last_action);
            self.stats.untrap_overrides += out.action_override.is_some() as u64;
        }
        if self.exploration.is_asleep(step) {
            self.stats.sleep_steps += 1;
        }

        // 2. Target handling (found_goal is re-checked every step, released L3MVN `main_llm_zeroshot.py`).
        let target = if cfg.detection_helper {
            let di = DetectionInput {
                step,
                episode: self.episode,
                map,
                seg: inp.seg,
                frame: inp.frame,
                target: self.target,
                detection_threshold: cfg.detection_threshold,
                min_pixels: cfg.min_detection_pixels,
                unknown: cfg.unknown_verdict,
                fusion: cfg.target_fusion.enabled.then_some(&cfg.target_fusion),
            };
            let (t, mark) = self.detection.step(&di, self.verifier.as_mut(), &mut self.stats);
            out.false_target = mark;
            t
        } else {
            plain_target(map, self.target)
        };

        // 3. Collision Helper goal (centroid of G_max, Eq. 3-4), held for a while.
        let holding = self.hold_active(step, map, &inp.planner);
        if cfg.collision_helper && cfg.collision_mode != CollisionMode::Untrap && ev.fired && !holding {
            if let Some((r, c)) = gmax_goal(map) {
                self.stats.collision_goals += 1;
                self.hold_until = Some(step.saturating_add(cfg.collision_hold_steps.max(1)));
                out.new_goal = self.write_point(goal, step, GoalKind::CollisionCentroid, r, c);
                return Ok(out);
            }
        }
        if holding {
            return Ok(out);
        }
        if let Some(t) = target {
            let (kind, region) = match t {
                TargetGoal::Target(r) => (GoalKind::Target, r),
                TargetGoal::FalseTarget(r) => (GoalKind::FalseTarget, r),
            };
            let was = self.current.as_ref().map(|c| c.kind);
            out.new_goal = self.write_region(goal, step, kind, map, &region);
            if out.new_goal && was != Some(kind) {
                match kind {
                    GoalKind::FalseTarget => self.stats.false_target_fallbacks += 1,
                    _ => self.stats.target_goals += 1,
                }
            }
            return Ok(out);
        }
        // The target goal disappeared (e.g. re-centred away): re-evaluate now.
        if matches!(
            self.current.as_ref().map(|c| c.kind),
            Some(GoalKind::Target | GoalKind::FalseTarget)
        ) {
            self.next_eval = step;
        }

        // 3b. Active second look at an undecided fused object (docs/detection.md).
        if cfg.detection_helper && cfg.target_fusion.enabled && cfg.active_look.enabled {
            let fusion = self.detection.fusion();
            match self.look.step(
                step,
                map,
                fusion,
                &cfg.target_fusion,
                &cfg.active_look,
                &mut self.stats,
            ) {
                LookDecision::Go(r, c) => {
                    out.new_goal = self.write_point(goal, step, GoalKind::Verify, r, c);
                    return Ok(out);
                }
                LookDecision::Ended => self.next_eval = step,
                LookDecision::Idle => {}
            }
        }

        // 4. Frontier goal at the cadence or on an event.
        let random_actions =
            cfg.frontier_rule() == FrontierRule::Random && cfg.random_mode == RandomMode::Actions;
        if random_actions && out.action_override.is_none() {
            const A: [Action; 3] = [Action::MoveForward, Action::TurnLeft, Action::TurnRight];
            out.action_override = Some(A[self.rng.gen_range(0..3)]);
        }
        if step < self.next_eval && !self.exploration.wakes_at(step) {
            return Ok(out);
        }
        self.next_eval = step.saturating_add(cfg.num_local_steps);
        out.new_goal = self.evaluate_frontiers(goal, step, map, random_actions);
        Ok(out)
    }

    /// Whether a collision hold is still on (clears it when expired or reached).
    fn hold_active(&mut self, step: u32, map: &MapView, planner: &PlannerStatus) -> bool {
        let Some(until) = self.hold_until else {
            return false;
        };
        let reached = self.current.as_ref().is_some_and(|c| {
            let d = cell_dist(map.agent_row, map.agent_col, c.row, c.col) * map.geometry.resolution_m;
            c.kind == GoalKind::CollisionCentroid && (d < self.cfg.collision_reach_m || planner.reached != 0)
        });
        if step >= until || reached {
            self.hold_until = None;
            self.next_eval = step; // a hold ending is an evaluation event
            false
        } else {
            true
        }
    }

    fn evaluate_frontiers(
        &mut self,
        goal: &mut LongTermGoal,
        step: u32,
        map: &MapView,
        random_actions: bool,
    ) -> bool {
        let cfg = &self.cfg;
        let frontiers = map.frontiers();
        let rule = cfg.frontier_rule();
        if rule == FrontierRule::Random {
            if random_actions {
                return self.write_point(goal, step, GoalKind::None, map.agent_row, map.agent_col);
            }
            let (r, c) = self.random_cell(map);
            self.stats.random_goals += 1;
            return self.write_point(goal, step, GoalKind::Random, r, c);
        }
        // Exploration Helper asleep: explore freely without the LLM.
        if cfg.exploration_helper && self.exploration.is_asleep(step) {
            return self.free_explore(goal, step, map);
        }
        let pick = match rule {
            FrontierRule::Nearest => nearest(frontiers),
            FrontierRule::CostUtility => {
                best_cost_utility(frontiers, &(0..frontiers.len()).collect::<Vec<_>>())
            }
            _ => {
                let scores = language_scores(
                    frontiers,
                    self.target,
                    self.scorer.as_mut(),
                    self.fallback.as_mut(),
                    &self.cfg,
                    &mut self.stats,
                );
                select_language(frontiers, &scores, &self.cfg)
            }
        };
        let Some(i) = pick else {
            return self.no_frontier(goal, step, map);
        };
        let f = frontiers[i];
        if self.cfg.exploration_helper && rule == FrontierRule::Language {
            // Exploration Helper (paper §IV-B-2): d (Eq. 5) to the current long-term goal.
            let d = self.dormant_distance(map);
            let cfg = &self.cfg;
            if self.exploration.update(
                step,
                Some((f.row, f.col)),
                d,
                cfg.dormant_threshold_m,
                cfg.unchanged_tolerance_cells,
                cfg.sleep_time,
            ) {
                self.stats.sleeps += 1;
                self.stats.sleep_steps += 1; // this step is the first asleep
                return self.free_explore(goal, step, map);
            }
        }
        self.stats.frontier_goals += 1;
        self.write_point(goal, step, GoalKind::Frontier, f.row, f.col)
    }

    fn dormant_distance(&self, map: &MapView) -> f32 {
        let Some(c) = self.current.as_ref() else {
            return f32::INFINITY;
        };
        let (ar, ac) = match self.cfg.dormant_reference {
            DormantReference::LivePose => (map.agent_row, map.agent_col),
            DormantReference::WindowCentre => {
                let h = map.size as i32 / 2;
                (map.origin_row + h, map.origin_col + h)
            }
        };
        cell_dist(ar, ac, c.row, c.col) * map.geometry.resolution_m
    }

    fn free_explore(&mut self, goal: &mut LongTermGoal, step: u32, map: &MapView) -> bool {
        self.stats.free_explore_goals += 1;
        let frontiers = map.frontiers();
        let stale = self.exploration.stale();
        let tol = self.cfg.unchanged_tolerance_cells as i32;
        let pick = match self.cfg.free_explore {
            FreeExploreRule::BestCostUtility => {
                let others: Vec<usize> = (0..frontiers.len())
                    .filter(|&i| {
                        stale.is_none_or(|(r, c)| {
                            (frontiers[i].row - r).abs().max((frontiers[i].col - c).abs()) > tol
                        })
                    })
                    .collect();
                best_cost_utility(frontiers, &others).map(|i| (frontiers[i].row, frontiers[i].col))
            }
            FreeExploreRule::Random => None,
        };
        let (r, c) = pick.unwrap_or_else(|| self.random_cell(map));
        self.write_point(goal, step, GoalKind::FreeExplore, r, c)
    }

    fn no_frontier(&mut self, goal: &mut LongTermGoal, step: u32, map: &MapView) -> bool {
        match self.cfg.no_frontier {
            NoFrontierRule::RandomGoal => {
                let (r, c) = self.random_cell(map);
                self.stats.random_goals += 1;
                self.write_point(goal, step, GoalKind::Random, r, c)
            }
            NoFrontierRule::Turn => {
                self.write_point(goal, step, GoalKind::None, map.agent_row, map.agent_col)
            }
        }
    }

    /// A uniformly random cell of the map window (global coordinates).
    fn random_cell(&mut self, map: &MapView) -> (i32, i32) {
        let s = map.size.max(1) as i32;
        (
            map.origin_row + self.rng.gen_range(0..s),
            map.origin_col + self.rng.gen_range(0..s),
        )
    }

    fn write_point(&mut self, goal: &mut LongTermGoal, step: u32, kind: GoalKind, r: i32, c: i32) -> bool {
        let w = write_point(&mut self.current, goal, self.episode, step, kind, r, c);
        self.stats.goal_updates += w as u64;
        w
    }

    fn write_region(
        &mut self,
        goal: &mut LongTermGoal,
        step: u32,
        kind: GoalKind,
        map: &MapView,
        g: &Region,
    ) -> bool {
        let w = write_region(&mut self.current, goal, self.episode, step, kind, map, g);
        self.stats.goal_updates += w as u64;
        w
    }
}
