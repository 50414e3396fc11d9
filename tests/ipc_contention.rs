//! The observation hand-off under CPU contention: many thousands of ping-pongs between two
//! processes while busy-looping threads (several per core) compete for every core. Before the
//! fix in `runtime/src/ipc/bench.rs` the peer left the iceoryx2 phase whenever 5 ms passed
//! without an observation, which this load causes within a few thousand messages (about one
//! run in four timed out waiting for an ack; `docs/reliability.md`). `TRIHELPER_BIN` runs the
//! test against another `trihelper` binary (e.g. one built before the fix).

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn exe() -> String {
    std::env::var("TRIHELPER_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_trihelper").to_string())
}

/// Busy threads in this process: `per_core` per core, until dropped. Each spins about 3 ms and
/// sleeps about 1 ms, so that the cores are never idle and wake-ups compete with each other, as
/// on a host that also runs other periodic processes (a constant spinner alone is gentler:
/// CFS favours the waking benchmark over it).
struct Hog {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Hog {
    fn start(per_core: usize) -> Hog {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..cores * per_core)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 1u64;
                    while !stop.load(Ordering::Relaxed) {
                        let t = std::time::Instant::now();
                        while t.elapsed() < std::time::Duration::from_millis(3) {
                            for _ in 0..1_000 {
                                x = std::hint::black_box(x.rotate_left(7) ^ 0x9e37_79b9);
                            }
                        }
                        std::thread::sleep(std::time::Duration::from_millis(1));
                    }
                })
            })
            .collect();
        Hog { stop, threads }
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn last_json(stdout: &[u8]) -> serde_json::Value {
    let text = String::from_utf8_lossy(stdout);
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or(serde_json::Value::Null)
}

#[test]
fn hand_offs_complete_under_a_cpu_hog_on_every_core() {
    let _hog = Hog::start(8);
    let runs = 4;
    let mut failures = Vec::new();
    for k in 0..runs {
        let out = Command::new(exe())
            .args(["bench", "ipc", "--messages", "3000", "--warmup", "10"])
            .stdin(Stdio::null())
            .output()
            .expect("start trihelper");
        if !out.status.success() {
            failures.push(format!(
                "run {k}: {}",
                String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {runs} runs lost a hand-off: {failures:?}",
        failures.len()
    );
}

#[test]
fn bench_ipc_runs_under_its_own_hog_and_pools_the_runs() {
    let out = Command::new(exe())
        .args([
            "bench",
            "ipc",
            "--messages",
            "2000",
            "--warmup",
            "10",
            "--runs",
            "3",
            "--hog",
        ])
        .stdin(Stdio::null())
        .output()
        .expect("start trihelper");
    let j = last_json(&out.stdout);
    assert!(
        out.status.success(),
        "bench failed: {j} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(j["runs"], 3);
    assert_eq!(j["completed"], 3);
    assert_eq!(j["samples"], 6000);
    assert!(j["hog_processes"].as_u64().unwrap_or(0) >= 1);
    let (p50, p99) = (
        j["median_us"].as_f64().unwrap_or(0.0),
        j["p99_us"].as_f64().unwrap_or(0.0),
    );
    assert!(p50 > 0.0 && p99 >= p50, "{j}");
}
