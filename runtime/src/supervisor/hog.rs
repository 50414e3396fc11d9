//! A CPU hog for contention tests and soaks: busy processes (`trihelper hog`, a hidden
//! subcommand), four per core by default, each spinning about 3 ms and sleeping about 1 ms. The
//! cores are never idle and the hog's own wake-ups compete with the runtime's, as on a loaded
//! onboard computer that runs other periodic processes. (A spinner that never sleeps is gentler:
//! the kernel's scheduler favours a waking process over it; `docs/reliability.md`.) The hog processes die with the process that started
//! them (`PR_SET_PDEATHSIG`) and are killed when the [`CpuHog`] is dropped.

use super::child::die_with_parent;
use crate::ipc::error::{IpcError, IpcResult};
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// The hidden subcommand that runs one spinner.
pub const HOG_SUBCOMMAND: &str = "hog";

/// Running hog processes.
pub struct CpuHog {
    children: Vec<Child>,
}

/// Hog processes per core by default.
pub const PER_CORE: usize = 4;

/// The default number of hog processes: [`PER_CORE`] per core this process may run on.
pub fn cores() -> usize {
    PER_CORE * std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl CpuHog {
    /// Starts `n` spinner processes of `exe` (a `trihelper` binary).
    pub fn start(exe: &Path, n: usize) -> IpcResult<CpuHog> {
        let mut hog = CpuHog { children: Vec::new() };
        for _ in 0..n {
            let mut cmd = Command::new(exe);
            cmd.arg(HOG_SUBCOMMAND)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null());
            die_with_parent(&mut cmd, libc::SIGKILL);
            let child = cmd.spawn().map_err(|e| IpcError::Os {
                what: format!("spawn CPU hog ({})", exe.display()),
                source: e,
            })?;
            hog.children.push(child);
        }
        tracing::info!(processes = n, "CPU hog started");
        Ok(hog)
    }

    pub fn processes(&self) -> usize {
        self.children.len()
    }
}

impl Drop for CpuHog {
    fn drop(&mut self) {
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The hog's body: 3 ms of busy work, 1 ms of sleep, until the parent dies (then the kernel's
/// SIGKILL ends it).
pub fn spin() -> ! {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    loop {
        let t = std::time::Instant::now();
        while t.elapsed() < std::time::Duration::from_millis(3) {
            for _ in 0..1_000 {
                x = std::hint::black_box(x.rotate_left(5) ^ 0x5851_f42d_4c95_7f2d);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}
