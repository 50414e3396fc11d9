//! `trihelper bench bridge`: what an external environment costs the environment stage against
//! the built-in world. One step is the stage's whole `step(action)`: for the peer, the command
//! out, the Python peer's reply (its checks and the copy of a fixed 640×480 RGB-D frame into
//! shared memory), the runtime's checks and its copy into the observation; for the built-in
//! world, the move and the render of the same size (colour, depth and labels). The two are timed
//! in the same process, alternating in blocks of 50 steps.

use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Instant;
use th_types::clock::ms_since;
use th_types::stats::quantile;
use th_types::{Action, Environment, Observation};
use th_world::EmbeddedWorld;
use trihelper_runtime::bridge::ExternalWorld;
use trihelper_runtime::config::{AppConfig, ConfigSources};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Steps timed on each side (after 20 warm-up steps each).
    #[arg(long, default_value_t = 1000)]
    steps: usize,
    /// Image width and height, pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// The Python with the bridge package (default: `TRIHELPER_PYTHON`, else `python3`).
    #[arg(long)]
    python: Option<PathBuf>,
    /// The peer script.
    #[arg(long, default_value = "bridges/python/examples/bench_peer.py")]
    peer: PathBuf,
    /// Config overrides, `section.key=value` (repeatable), for the built-in world.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Kills the peer if the bench stops early.
struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

fn spawn_peer(a: &Args, prefix: &str) -> anyhow::Result<Peer> {
    anyhow::ensure!(
        a.peer.is_file(),
        "{} not found: run `trihelper bench bridge` from the repository root, or pass --peer",
        a.peer.display()
    );
    let python = a
        .python
        .clone()
        .or_else(|| std::env::var_os("TRIHELPER_PYTHON").map(PathBuf::from))
        .unwrap_or_else(|| "python3".into());
    let probe = Command::new(&python)
        .args(["-c", "import trihelper_bridge"])
        .env("PYTHONPATH", package_path(a))
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    anyhow::ensure!(
        probe.status.success(),
        "{} cannot import trihelper_bridge: pip install ./bridges/python (or pass --python)\n{}",
        python.display(),
        String::from_utf8_lossy(&probe.stderr).trim()
    );
    let child = Command::new(&python)
        .arg(&a.peer)
        .args(["--prefix", prefix, "--timeout", "30"])
        .env("PYTHONPATH", package_path(a))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {}", a.peer.display()))?;
    Ok(Peer(child))
}

/// `bridges/python` next to the peer script, so an uninstalled checkout works too.
fn package_path(a: &Args) -> PathBuf {
    a.peer
        .parent()
        .and_then(|p| p.parent())
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// A walk that keeps the built-in agent moving: turns and forward steps.
const WALK: [Action; 4] = [
    Action::MoveForward,
    Action::TurnLeft,
    Action::MoveForward,
    Action::TurnRight,
];

/// Times `n` steps of `env` into `out`, resetting (untimed) when an episode ends.
fn block(
    env: &mut dyn Environment,
    obs: &mut Observation,
    n: usize,
    k: &mut usize,
    out: &mut Vec<f64>,
) -> anyhow::Result<()> {
    for _ in 0..n {
        let t0 = Instant::now();
        let r = env.step(WALK[*k % WALK.len()], obs);
        let dt = ms_since(t0);
        *k += 1;
        match r {
            Ok(info) => {
                out.push(dt);
                if info.done {
                    env.reset(0, obs)?;
                }
            }
            Err(th_types::EnvError::EpisodeOver) => {
                env.reset(0, obs)?;
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

fn stats(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (
        quantile(v, 0.5).unwrap_or(0.0),
        quantile(v, 0.99).unwrap_or(0.0),
        v.last().copied().unwrap_or(0.0),
    )
}

pub fn run(a: Args) -> anyhow::Result<()> {
    anyhow::ensure!(a.steps >= 1, "--steps must be at least 1");
    let mut src = ConfigSources::default();
    src.set("world.width", a.width as i64);
    src.set("world.height", a.height as i64);
    src.set("world.episodes", 1i64);
    src.set("world.max_steps", 100_000i64);
    let prefix = format!("thbench_{}_", std::process::id());
    src.set("runtime.external.prefix", prefix.clone());
    for s in &a.set {
        src.push_override_str(s)?;
    }
    let cfg = AppConfig::load(&src)?;

    let mut builtin = EmbeddedWorld::new(&cfg.world)?;
    builtin.set_render_rgb(true);
    let mut peer_world = ExternalWorld::new(&cfg)?;
    let _peer = spawn_peer(&a, &prefix)?;
    let mut obs_b = Observation::new_boxed();
    let mut obs_p = Observation::new_boxed();
    builtin.reset(0, &mut obs_b)?;
    peer_world
        .reset(0, &mut obs_p)
        .context("the bench peer did not answer")?;
    eprintln!(
        "bench bridge: {} steps each at {}x{}, built-in world {} vs the Python peer (prefix {prefix})",
        a.steps, a.width, a.height, cfg.world.preset
    );

    let (mut tb, mut tp) = (Vec::with_capacity(a.steps), Vec::with_capacity(a.steps));
    let (mut kb, mut kp) = (0usize, 0usize);
    let mut warm = Vec::new();
    block(&mut builtin, &mut obs_b, 20, &mut kb, &mut warm)?;
    block(&mut peer_world, &mut obs_p, 20, &mut kp, &mut warm)?;
    let t0 = Instant::now();
    let mut last_note = Instant::now();
    while tb.len() < a.steps || tp.len() < a.steps {
        let nb = (a.steps - tb.len().min(a.steps)).min(50);
        let np = (a.steps - tp.len().min(a.steps)).min(50);
        block(&mut builtin, &mut obs_b, nb, &mut kb, &mut tb)?;
        block(&mut peer_world, &mut obs_p, np, &mut kp, &mut tp)?;
        if last_note.elapsed().as_secs_f64() > 5.0 {
            eprintln!("  {} / {} steps each", tb.len().min(tp.len()), a.steps);
            last_note = Instant::now();
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let counters = peer_world.counters();
    drop(peer_world); // sends "end": the peer exits
    let (b50, b99, bmax) = stats(&mut tb);
    let (p50, p99, pmax) = stats(&mut tp);
    let overhead = p99 - b99;
    eprintln!("  built-in world step: p50 {b50:.3} ms, p99 {b99:.3} ms, max {bmax:.3} ms");
    eprintln!("  Python peer step:    p50 {p50:.3} ms, p99 {p99:.3} ms, max {pmax:.3} ms");
    eprintln!("  the bridge adds {overhead:+.3} ms at p99 (target <= 1 ms)");
    let r = json!({
        "steps": a.steps, "width": a.width, "height": a.height, "wall_s": wall_s,
        "builtin_p50_ms": b50, "builtin_p99_ms": b99, "builtin_max_ms": bmax,
        "peer_p50_ms": p50, "peer_p99_ms": p99, "peer_max_ms": pmax,
        "overhead_p99_ms": overhead, "target_overhead_p99_ms": 1.0, "met": overhead <= 1.0,
        "malformed": counters.malformed, "stale": counters.stale, "timeouts": counters.timeouts,
    });
    println!("{r}");
    Ok(())
}
