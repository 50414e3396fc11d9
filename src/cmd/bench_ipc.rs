//! `trihelper bench ipc`: observation hand-off latency between two processes, iceoryx2 zero-copy
//! against a Unix-socket copy of the same bytes; with `--runs N` the benchmark is repeated (a
//! fresh peer each time) and pooled, with `--hog` under a busy-looping process per core. Last
//! stdout line is JSON; the exit status is non-zero when a run did not complete.

use serde_json::json;
use std::path::PathBuf;
use std::time::Duration;
use th_types::stats::quantile;
use trihelper_runtime::ipc::bench::{bench_ipc, bench_ipc_peer, BenchIpcOptions};
use trihelper_runtime::supervisor::hog::{cores, CpuHog};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Measured messages per transport and run.
    #[arg(long, default_value_t = 1000)]
    pub messages: usize,
    /// Warm-up messages (not measured).
    #[arg(long, default_value_t = 50)]
    pub warmup: usize,
    /// Runs, each with a fresh peer process; the latencies are pooled over the completed runs.
    #[arg(long, default_value_t = 1)]
    pub runs: usize,
    /// Run under contention: `trihelper hog` processes (four per core, each busy 3 ms of every
    /// 4) for the whole benchmark.
    #[arg(long)]
    pub hog: bool,
    /// Number of hog processes (default: four per core).
    #[arg(long)]
    pub hogs: Option<usize>,
    /// How long either side waits for the other's next message, ms.
    #[arg(long, default_value_t = 10_000)]
    pub timeout_ms: u64,
    /// Internal: run as the receiving peer.
    #[arg(long, hide = true)]
    pub peer: bool,
    #[arg(long, hide = true)]
    pub prefix: Option<String>,
    #[arg(long, hide = true)]
    pub socket: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let timeout = Duration::from_millis(a.timeout_ms.max(1));
    if a.peer {
        let prefix = a.prefix.ok_or_else(|| anyhow::anyhow!("--peer needs --prefix"))?;
        let socket = a.socket.ok_or_else(|| anyhow::anyhow!("--peer needs --socket"))?;
        bench_ipc_peer(&prefix, &socket, timeout)?;
        return Ok(());
    }
    let exe = std::env::current_exe()?;
    let hog_n = if a.hog || a.hogs.is_some() {
        a.hogs.unwrap_or_else(cores)
    } else {
        0
    };
    let _hog = if hog_n > 0 {
        Some(CpuHog::start(&exe, hog_n)?)
    } else {
        None
    };
    let opts = BenchIpcOptions {
        exe,
        messages: a.messages.max(1),
        warmup: a.warmup,
        timeout,
    };
    let runs = a.runs.max(1);
    let (mut ice, mut sock, mut errors, mut per_run) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..runs {
        match bench_ipc(&opts) {
            Ok(r) => {
                eprintln!(
                    "run {}/{runs}: iceoryx2 median {:.1} us, p99 {:.1} us; unix socket median {:.1} us, p99 {:.1} us",
                    k + 1,
                    r.median_us,
                    r.p99_us,
                    r.socket_median_us,
                    r.socket_p99_us
                );
                ice.extend_from_slice(&r.ice_samples_us);
                sock.extend_from_slice(&r.socket_samples_us);
                per_run.push(
                    json!({"median_us": r.median_us, "p99_us": r.p99_us, "max_us": r.max_us,
                                    "socket_p99_us": r.socket_p99_us}),
                );
            }
            Err(e) => {
                eprintln!("run {}/{runs} failed: {e}", k + 1);
                errors.push(e.to_string());
            }
        }
    }
    ice.sort_by(f64::total_cmp);
    sock.sort_by(f64::total_cmp);
    let completed = runs - errors.len();
    let q = |v: &[f64], p: f64| quantile(v, p).unwrap_or(0.0);
    let p99 = q(&ice, 0.99);
    let sp99 = q(&sock, 0.99);
    println!(
        "{completed}/{runs} runs completed{}; iceoryx2: median {:.1} us, p99 {:.1} us; unix socket: median {:.1} us, p99 {:.1} us ({} bytes)",
        if hog_n > 0 { format!(" under {hog_n} hog processes") } else { String::new() },
        q(&ice, 0.5),
        p99,
        q(&sock, 0.5),
        sp99,
        std::mem::size_of::<th_types::Observation>()
    );
    println!(
        "{}",
        json!({
            "runs": runs, "completed": completed, "errors": errors, "hog_processes": hog_n,
            "bytes": std::mem::size_of::<th_types::Observation>(), "messages": opts.messages,
            "samples": ice.len(),
            "median_us": q(&ice, 0.5), "p99_us": p99, "max_us": q(&ice, 1.0),
            "socket_median_us": q(&sock, 0.5), "socket_p99_us": sp99,
            "socket_max_us": q(&sock, 1.0),
            "p99_ratio": if p99 > 0.0 { sp99 / p99 } else { 0.0 },
            "per_run": per_run,
        })
    );
    anyhow::ensure!(completed == runs, "{} of {runs} runs failed", errors.len());
    Ok(())
}
