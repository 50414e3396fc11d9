//! Stage child processes: spawned with `PR_SET_PDEATHSIG` so they die with the supervisor,
//! reaped with `waitpid`, restarted with backoff.

use crate::ipc::error::{IpcError, IpcResult};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use th_types::StageId;

/// Makes the child started by `cmd` receive `signal` when this process dies
/// (`PR_SET_PDEATHSIG`), and exit at once when this process died before the child got there.
pub fn die_with_parent(cmd: &mut Command, signal: libc::c_int) {
    let parent = std::process::id();
    // SAFETY: the pre-exec hook only calls async-signal-safe functions (prctl, getppid, _exit).
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, signal as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The parent may have died before prctl: then exit at once.
            if std::os::unix::process::parent_id() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// How to start one stage process.
#[derive(Debug, Clone)]
pub struct ChildSpec {
    pub exe: std::path::PathBuf,
    pub args: Vec<String>,
}

/// A running (or dead) stage process.
pub struct StageChild {
    pub stage: StageId,
    pub spec: ChildSpec,
    pub child: Option<Child>,
    pub restarts: u32,
    /// When the restarts of the last [`BACKOFF_WINDOW`] happened (the backoff grows with them).
    recent: Vec<Instant>,
}

/// Restarts older than this no longer lengthen the backoff: a stage that crashes once an hour in
/// a long soak restarts as fast as after its first crash.
pub const BACKOFF_WINDOW: Duration = Duration::from_secs(60);

impl StageChild {
    /// Spawns the stage process.
    pub fn spawn(stage: StageId, spec: ChildSpec) -> IpcResult<StageChild> {
        let mut c = StageChild {
            stage,
            spec,
            child: None,
            restarts: 0,
            recent: Vec::new(),
        };
        c.start()?;
        Ok(c)
    }

    fn start(&mut self) -> IpcResult<()> {
        let mut cmd = Command::new(&self.spec.exe);
        cmd.args(&self.spec.args).stdin(Stdio::null());
        die_with_parent(&mut cmd, libc::SIGTERM);
        let child = cmd.spawn().map_err(|e| IpcError::Os {
            what: format!("spawn stage {} ({})", self.stage.name(), self.spec.exe.display()),
            source: e,
        })?;
        tracing::info!(
            stage = self.stage.name(),
            pid = child.id(),
            "stage process started"
        );
        self.child = Some(child);
        Ok(())
    }

    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    /// Reaps the child if it exited (`waitpid(WNOHANG)`); returns its exit status then.
    pub fn reap(&mut self) -> Option<ExitStatus> {
        let c = self.child.as_mut()?;
        match c.try_wait() {
            Ok(Some(st)) => {
                self.child = None;
                Some(st)
            }
            Ok(None) => None,
            Err(_) => {
                self.child = None;
                None
            }
        }
    }

    /// Whether the process is (still) running.
    pub fn alive(&self) -> bool {
        self.child.is_some()
    }

    /// Sends SIGKILL (test chaos, or a hung stage).
    pub fn kill(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
        }
    }

    /// Stops the process (SIGSTOP) for `stall`, then continues it (SIGCONT) from a helper
    /// thread: a stage that stalls past its budget without crashing (soak chaos).
    pub fn stall(&self, stall: Duration) {
        let Some(pid) = self.pid() else { return };
        // SAFETY: plain kill(2) on our own child.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGSTOP) };
        std::thread::spawn(move || {
            std::thread::sleep(stall);
            // SAFETY: as above; a pid that already exited (and was reaped) gets ESRCH.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGCONT) };
        });
    }

    /// Resident memory of the process, KiB (`VmRSS` in `/proc/PID/status`).
    pub fn rss_kib(&self) -> Option<u64> {
        rss_kib(self.pid()?)
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        if let Some(pid) = self.pid() {
            // SAFETY: plain kill(2) on our own child.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) };
        }
    }

    /// Backoff before restart number `n` (0-based): `base * 2^n`, capped at 2 s.
    pub fn backoff(base_ms: u64, n: u32) -> Duration {
        Duration::from_millis(base_ms.saturating_mul(1u64 << n.min(16)).min(2000))
    }

    /// Restarts the (dead, reaped) process after the backoff, which doubles with each restart
    /// within the last [`BACKOFF_WINDOW`].
    pub fn restart(&mut self, base_backoff_ms: u64) -> IpcResult<()> {
        self.kill();
        self.wait_exit(Duration::from_secs(2));
        self.recent.retain(|t| t.elapsed() < BACKOFF_WINDOW);
        std::thread::sleep(Self::backoff(base_backoff_ms, self.recent.len() as u32));
        self.recent.push(Instant::now());
        self.restarts += 1;
        self.start()
    }

    /// Waits up to `timeout` for the process to exit, then SIGKILLs and reaps it.
    pub fn wait_exit(&mut self, timeout: Duration) {
        let t0 = Instant::now();
        while self.child.is_some() && t0.elapsed() < timeout {
            if self.reap().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for StageChild {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Resident memory of process `pid`, KiB (`VmRSS` in `/proc/PID/status`), `None` when it is gone.
pub fn rss_kib(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
