//! `trihelper bench ipc`: observation hand-off latency between two processes, iceoryx2 zero-copy
//! against a Unix-socket copy of the same bytes; last stdout line is JSON.

use std::path::PathBuf;
use trihelper_runtime::ipc::bench::{bench_ipc, bench_ipc_peer, BenchIpcOptions};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Measured messages per transport.
    #[arg(long, default_value_t = 1000)]
    pub messages: usize,
    /// Warm-up messages (not measured).
    #[arg(long, default_value_t = 50)]
    pub warmup: usize,
    /// Internal: run as the receiving peer.
    #[arg(long, hide = true)]
    pub peer: bool,
    #[arg(long, hide = true)]
    pub prefix: Option<String>,
    #[arg(long, hide = true)]
    pub socket: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.peer {
        let prefix = a.prefix.ok_or_else(|| anyhow::anyhow!("--peer needs --prefix"))?;
        let socket = a.socket.ok_or_else(|| anyhow::anyhow!("--peer needs --socket"))?;
        bench_ipc_peer(&prefix, &socket)?;
        return Ok(());
    }
    let r = bench_ipc(&BenchIpcOptions {
        exe: std::env::current_exe()?,
        messages: a.messages.max(1),
        warmup: a.warmup,
    })?;
    println!(
        "iceoryx2: median {:.1} us, p99 {:.1} us; unix socket: median {:.1} us, p99 {:.1} us ({} bytes)",
        r.median_us, r.p99_us, r.socket_median_us, r.socket_p99_us, r.bytes
    );
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}
