//! The bridge against peers written here: one that serves the embedded world (its answers must
//! equal the world's own frames), malformed ones, one that never connects and one that dies.

use super::contract::*;
use super::external::ExternalWorld;
use crate::config::{AppConfig, WorldBackendKind};
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};
use th_types::{Action, Environment, Observation, Oracle};
use th_world::EmbeddedWorld;

static N: AtomicU32 = AtomicU32::new(0);

fn prefix() -> String {
    format!(
        "thbt{}_{}_",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

fn app(prefix: &str) -> AppConfig {
    let mut cfg = AppConfig::default();
    cfg.world.width = 96;
    cfg.world.height = 72;
    cfg.world.episodes = 2;
    cfg.world.viewpoint_stride_cells = 4;
    cfg.world.preset = "gibson".into();
    cfg.runtime.world_backend = WorldBackendKind::External;
    cfg.runtime.external.prefix = prefix.into();
    cfg.runtime.external.connect_timeout_ms = 5_000;
    cfg.runtime.external.reply_timeout_ms = 2_000;
    cfg
}

/// How a test peer answers a command: `None` = no answer.
type Answer = Box<dyn FnMut(&PeerCommand, &mut PeerObservation) -> Option<()> + Send>;

/// Runs a peer on `prefix` in a thread until it gets `KIND_END` or `stop_after` commands.
fn spawn_peer(prefix: String, stop_after: usize, mut answer: Answer) -> std::thread::JoinHandle<usize> {
    std::thread::spawn(move || {
        let mut config = iceoryx2::config::Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes()).expect("prefix");
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .expect("peer node");
        let (cmds, obs) = super::external::open_services(&node).expect("the services");
        let sub = cmds.subscriber_builder().create().expect("subscriber");
        let publ = obs.publisher_builder().create().expect("publisher");
        let mut handled = 0;
        let t0 = Instant::now();
        while handled < stop_after && t0.elapsed() < Duration::from_secs(60) {
            let Some(s) = sub.receive().expect("receive") else {
                std::thread::sleep(Duration::from_micros(50));
                continue;
            };
            let cmd = *s.payload();
            drop(s);
            if cmd.kind == KIND_END {
                break;
            }
            handled += 1;
            let mut sample = publ.loan_uninit().expect("loan");
            // SAFETY: PeerObservation is plain old data (every bit pattern valid).
            let p: &mut PeerObservation = unsafe { &mut *sample.payload_mut().as_mut_ptr() };
            p.seq = cmd.seq;
            p.episode_index = cmd.episode_index;
            p.width = cmd.width;
            p.height = cmd.height;
            p._pad = 0;
            p._pad2 = 0;
            if answer(&cmd, p).is_some() {
                // SAFETY: as above.
                let sample = unsafe { sample.assume_init() };
                sample.send().expect("send");
            }
        }
        handled
    })
}

/// A peer that serves `world`'s frames, as a robot driver would serve its sensors.
fn world_peer(mut world: EmbeddedWorld) -> Answer {
    let mut o = Observation::new_boxed();
    Box::new(move |cmd, p| {
        let done = if cmd.kind == KIND_RESET {
            world.reset(cmd.episode_index as usize, &mut o).expect("reset");
            false
        } else {
            let a = Action::from_u8(cmd.action).expect("action");
            world.step(a, &mut o).expect("step").done
        };
        let n = o.pixels();
        p.rgb[..n * 3].copy_from_slice(o.rgb_slice());
        p.depth[..n].copy_from_slice(o.depth_slice());
        (p.x, p.y, p.yaw, p.tilt_deg) = (o.pose.x, o.pose.y, o.pose.yaw, o.tilt_deg);
        p.goal = o.goal as u32;
        p.step = o.step;
        p.done = done as u8;
        p.collided = 0;
        let m = world.metrics();
        (p.has_metrics, p.success, p.spl, p.soft_spl, p.dtg) =
            (1, m.success as u8 as f32, m.spl, m.soft_spl, m.dtg);
        let id = world
            .episode_spec(cmd.episode_index as usize)
            .map(|e| e.id.clone())
            .unwrap_or_default();
        p.episode_id = [0; EPISODE_ID_BYTES];
        p.episode_id[..id.len().min(EPISODE_ID_BYTES)]
            .copy_from_slice(&id.as_bytes()[..id.len().min(EPISODE_ID_BYTES)]);
        Some(())
    })
}

const PLAN: [Action; 6] = [
    Action::MoveForward,
    Action::TurnLeft,
    Action::MoveForward,
    Action::LookDown,
    Action::TurnRight,
    Action::MoveForward,
];

#[test]
fn a_peer_serving_the_embedded_world_gives_the_world_s_own_frames() {
    let pre = prefix();
    let cfg = app(&pre);
    let mut direct = EmbeddedWorld::new(&cfg.world).expect("world");
    let peer = spawn_peer(
        pre,
        usize::MAX,
        world_peer(EmbeddedWorld::new(&cfg.world).expect("world")),
    );
    let mut ext = ExternalWorld::new(&cfg).expect("external world");
    let (mut a, mut b) = (Observation::new_boxed(), Observation::new_boxed());
    for ep in 0..2 {
        let ia = direct.reset(ep, &mut a).expect("reset");
        let ib = ext.reset(ep, &mut b).expect("reset through the bridge");
        assert_eq!(ia.goal, ib.goal);
        assert_eq!(ia.episode, ib.episode, "the key of the peer's episode id");
        for act in PLAN {
            let sa = direct.step(act, &mut a).expect("step");
            let sb = ext.step(act, &mut b).expect("step through the bridge");
            assert_eq!(sa.done, sb.done);
            assert_eq!(a.depth_slice(), b.depth_slice());
            assert_eq!(a.rgb_slice(), b.rgb_slice());
            assert_eq!(
                (a.pose, a.tilt_deg, a.goal, a.episode),
                (b.pose, b.tilt_deg, b.goal, b.episode)
            );
        }
        assert_eq!(direct.metrics().spl, ext.metrics().spl);
    }
    assert_eq!(ext.counters().malformed, 0);
    drop(ext);
    peer.join().expect("peer thread");
}

#[test]
fn malformed_answers_are_named_errors_and_the_run_goes_on() {
    let pre = prefix();
    let cfg = app(&pre);
    // Answers in turn: a good reset, then one broken step each, each after a good reset.
    let mut k = 0usize;
    let peer = spawn_peer(
        pre,
        usize::MAX,
        Box::new(move |cmd, p| {
            p.goal = 0;
            p.tilt_deg = 0.0;
            (p.x, p.y, p.yaw) = (0.0, 0.0, 0.0);
            p.done = 0;
            p.collided = 0;
            p.has_metrics = 0;
            p.episode_id = [0; EPISODE_ID_BYTES];
            p.depth[..(cmd.width * cmd.height) as usize].fill(1.0);
            if cmd.kind == KIND_ACTION {
                k += 1;
                match k {
                    1 => p.width = 100_000,
                    2 => p.x = f32::NAN,
                    3 => p.goal = 77,
                    4 => p.done = 7,
                    5 => p.episode_index = 99,
                    6 => p.depth[0] = f32::INFINITY,
                    _ => {}
                }
            }
            Some(())
        }),
    );
    let mut ext = ExternalWorld::new(&cfg).expect("external world");
    let mut o = Observation::new_boxed();
    let mut errors = Vec::new();
    for _ in 0..5 {
        ext.reset(0, &mut o).expect("reset");
        errors.push(
            ext.step(Action::MoveForward, &mut o)
                .expect_err("broken answer")
                .to_string(),
        );
    }
    for (e, needle) in errors
        .iter()
        .zip(["image size", "`x`", "`goal` 77", "`done` is 7", "episode_index"])
    {
        assert!(e.contains(needle), "{e} should name {needle}");
    }
    // A bad depth pixel is repaired (read as no reading) and counted, not fatal.
    ext.reset(0, &mut o).expect("reset");
    ext.step(Action::MoveForward, &mut o)
        .expect("step with one bad depth pixel");
    assert_eq!(o.depth_slice()[0], 0.0);
    assert_eq!(ext.counters().malformed, 5);
    assert_eq!(ext.counters().bad_depth, 1);
    drop(ext);
    peer.join().expect("peer thread");
}

#[test]
fn a_peer_that_never_connects_or_dies_ends_the_episode_not_the_run() {
    let pre = prefix();
    let mut cfg = app(&pre);
    cfg.runtime.external.connect_timeout_ms = 300;
    cfg.runtime.external.reply_timeout_ms = 300;
    let mut ext = ExternalWorld::new(&cfg).expect("external world");
    let mut o = Observation::new_boxed();
    let e = ext.reset(0, &mut o).expect_err("nobody there").to_string();
    assert!(
        e.contains("no environment peer connected") && e.contains(&pre),
        "{e}"
    );
    // A peer that answers the reset and one step, then stops answering (dead).
    let world = EmbeddedWorld::new(&cfg.world).expect("world");
    let peer = spawn_peer(pre.clone(), 2, world_peer(world));
    ext.reset(0, &mut o).expect("reset");
    ext.step(Action::TurnLeft, &mut o).expect("one step");
    let e = ext
        .step(Action::TurnLeft, &mut o)
        .expect_err("dead peer")
        .to_string();
    assert!(e.contains("did not answer"), "{e}");
    peer.join().expect("peer thread");
    // It reconnects (a new process) and the next episode runs.
    let world = EmbeddedWorld::new(&cfg.world).expect("world");
    let peer = spawn_peer(pre, usize::MAX, world_peer(world));
    ext.reset(1, &mut o).expect("reset after the reconnect");
    ext.step(Action::MoveForward, &mut o).expect("step");
    assert_eq!(ext.counters().timeouts, 1);
    drop(ext);
    peer.join().expect("peer thread");
}

/// Wraps `inner` so that its answer to the action `k` of every episode (1-based) has `done`
/// set: the peer ends the episode for its own reason.
fn ending_after(k: u32, mut inner: Answer) -> Answer {
    let mut steps = 0u32;
    Box::new(move |cmd, p| {
        inner(cmd, p)?;
        steps = if cmd.kind == KIND_RESET { 0 } else { steps + 1 };
        if steps == k {
            p.done = 1;
        }
        Some(())
    })
}

#[test]
fn an_episode_the_peer_ends_is_env_ended_not_step_limit() {
    use crate::stages::EnvStage;
    use th_types::{ActionMsg, GtFrame};
    let pre = prefix();
    let mut cfg = app(&pre);
    cfg.world.max_steps = 6;
    let world = EmbeddedWorld::new(&cfg.world).expect("world");
    let peer = spawn_peer(pre, usize::MAX, ending_after(3, world_peer(world)));
    let ext = ExternalWorld::new(&cfg).expect("external world");
    let mut env = EnvStage::with_world(Box::new(ext), &cfg);
    let (mut o, mut gt) = (Observation::new_boxed(), GtFrame::new_boxed());
    let act = |a: Action| ActionMsg {
        action: a as u8,
        ..ActionMsg::default()
    };
    // Episode 0: the peer ends it after 3 of the 6 allowed steps.
    env.reset(0, &mut o, &mut gt).expect("reset");
    let mut last = None;
    for _ in 0..3 {
        last = Some(env.step(&act(Action::TurnLeft), &mut o, &mut gt).expect("step"));
    }
    assert!(last.expect("stepped").done, "the peer's done ends the episode");
    assert_eq!(env.stop_reason().name(), "env_ended");
    // Episode 1: the agent stops before the peer would end it: the agent's stop.
    env.reset(1, &mut o, &mut gt).expect("reset");
    env.step(&act(Action::TurnLeft), &mut o, &mut gt).expect("step");
    assert!(env.step(&act(Action::Stop), &mut o, &mut gt).expect("step").done);
    assert_eq!(env.stop_reason().name(), "agent_stop");
    drop(env);
    peer.join().expect("peer thread");
}

#[test]
fn an_episode_that_reaches_max_steps_is_step_limit_even_when_the_peer_says_done() {
    use crate::stages::EnvStage;
    use th_types::{ActionMsg, GtFrame};
    let pre = prefix();
    let mut cfg = app(&pre);
    cfg.world.max_steps = 3;
    cfg.world.episodes = 1;
    let world = EmbeddedWorld::new(&cfg.world).expect("world");
    // The peer's own limit is the agent's: its done at step 3 is the step limit's.
    let peer = spawn_peer(pre, usize::MAX, ending_after(3, world_peer(world)));
    let ext = ExternalWorld::new(&cfg).expect("external world");
    let mut env = EnvStage::with_world(Box::new(ext), &cfg);
    let (mut o, mut gt) = (Observation::new_boxed(), GtFrame::new_boxed());
    env.reset(0, &mut o, &mut gt).expect("reset");
    let turn = ActionMsg {
        action: Action::TurnRight as u8,
        ..ActionMsg::default()
    };
    let steps: Vec<bool> = (0..3)
        .map(|_| env.step(&turn, &mut o, &mut gt).expect("step").done)
        .collect();
    assert_eq!(steps, [false, false, true]);
    assert_eq!(env.stop_reason().name(), "step_limit");
    drop(env);
    peer.join().expect("peer thread");
}
