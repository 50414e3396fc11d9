//! A CPU hog for contention tests and soaks: one busy-looping process per core (`trihelper hog`,
//! a hidden subcommand), so that every stage competes for its core with a process that never
//! sleeps, as on a loaded onboard computer. The hog processes die with the process that started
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

/// One hog per core this process may run on.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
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

/// The spinner's body: busy work until the parent dies (then the kernel's SIGKILL ends it).
pub fn spin() -> ! {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    loop {
        for _ in 0..1_000_000 {
            x = std::hint::black_box(x.rotate_left(5) ^ 0x5851_f42d_4c95_7f2d);
        }
    }
}
