//! One run's iceoryx2 domain: a unique resource prefix, the config built from it, the node, the
//! start-up janitor, the `/dev/shm` free-space check and the final removal of leftovers.

use super::error::{ice, IpcError, IpcResult};
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// Where iceoryx2 keeps its static node and service files (its built-in default root path).
pub const ICEORYX_ROOT: &str = "/tmp/iceoryx2";
/// Environment variable a child stage reads its prefix from when `--prefix` is not given.
pub const PREFIX_ENV: &str = "TRIHELPER_IPC_PREFIX";

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A fresh, process-unique prefix `th<pid>_<n>_` (the iceoryx2 0.10 documentation: one prefix per run/test).
pub fn unique_prefix() -> String {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("th{}_{}_", std::process::id(), n)
}

/// Checks that `prefix` is a short, plain file-name part.
pub fn check_prefix(prefix: &str) -> IpcResult<()> {
    let ok = !prefix.is_empty()
        && prefix.len() <= 32
        && prefix.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_');
    if ok {
        Ok(())
    } else {
        Err(IpcError::BadPrefix(prefix.to_string()))
    }
}

/// The iceoryx2 config of a run: defaults plus the run's prefix (never `global_config()`, whose
/// lookup depends on the working directory, the iceoryx2 0.10 documentation).
pub fn config_for(prefix: &str) -> IpcResult<Config> {
    check_prefix(prefix)?;
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(ice("prefix"))?;
    Ok(config)
}

/// Creates this process's single node (the iceoryx2 0.10 documentation: one process, one node). Signal handling
/// is left to the runtime (`SignalHandlingMode::Disabled`) because it installs its own handlers.
pub fn create_node(config: &Config, name: &str) -> IpcResult<Node<ipc::Service>> {
    let node_name: NodeName = name.try_into().map_err(ice("node name"))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ice(format!("create node {name}")))
}

/// Start-up janitor (the iceoryx2 0.10 documentation): removes the resources of dead nodes of this domain.
/// Returns how many dead nodes were cleaned.
pub fn janitor(config: &Config) -> IpcResult<usize> {
    let mut cleaned = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                cleaned += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(ice("list nodes"))?;
    Ok(cleaned)
}

/// Free bytes of the file system at `path` (statvfs).
pub fn free_bytes(path: &str) -> IpcResult<u64> {
    let c = std::ffi::CString::new(path).map_err(|_| IpcError::Protocol(format!("bad path {path}")))?;
    // SAFETY: an all-zero statvfs (plain integers) is a valid out-parameter.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated string and `st` a valid, writable statvfs.
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    if rc != 0 {
        return Err(IpcError::Os {
            what: format!("statvfs({path})"),
            source: std::io::Error::last_os_error(),
        });
    }
    Ok(st.f_bavail as u64 * st.f_frsize as u64)
}

/// Fails with [`IpcError::ShmTooSmall`] when `/dev/shm` has less than `need` bytes free. The
/// segments are sparse, so a too-small tmpfs would only fail later with SIGBUS (the iceoryx2 0.10 documentation).
pub fn check_shm_space(need: u64) -> IpcResult<()> {
    let free = free_bytes(SHM_DIR)?;
    if free < need {
        return Err(IpcError::ShmTooSmall {
            free_mib: free >> 20,
            need_mib: need.div_ceil(1 << 20),
        });
    }
    Ok(())
}

/// Names of the files under `/dev/shm` and the iceoryx2 root whose name starts with `prefix`.
pub fn leftovers(prefix: &str) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    collect_prefixed(std::path::Path::new(SHM_DIR), prefix, &mut out, 0);
    collect_prefixed(std::path::Path::new(ICEORYX_ROOT), prefix, &mut out, 0);
    out
}

fn collect_prefixed(dir: &std::path::Path, prefix: &str, out: &mut Vec<std::path::PathBuf>, depth: u32) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for entry in rd.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        if name.to_string_lossy().starts_with(prefix) {
            out.push(path);
        } else if depth < 3 && entry.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            collect_prefixed(&path, prefix, out, depth + 1);
        }
    }
}

/// Removes what a finished run leaves behind: runs the janitor, then deletes the remaining
/// `<prefix>*` files (at least the 16-byte `global_mgmt` object, the iceoryx2 0.10 documentation). Call it only
/// when no process of the run is alive any more. Returns the number of files removed.
pub fn remove_leftovers(prefix: &str) -> usize {
    if let Ok(config) = config_for(prefix) {
        let _ = janitor(&config);
    }
    let mut removed = 0;
    for path in leftovers(prefix) {
        let r = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if r.is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Removes the leftovers of earlier runs whose supervisor died (SIGKILL, power loss): every
/// `th<pid>_<n>_` prefix in `/dev/shm`, under the iceoryx2 root and among the run's temporary
/// config files whose `<pid>` is no longer alive. Returns the prefixes cleaned.
pub fn clean_dead_runs() -> Vec<String> {
    let mut prefixes = std::collections::BTreeSet::new();
    let tmp = std::env::temp_dir();
    for dir in [
        std::path::Path::new(SHM_DIR),
        std::path::Path::new(ICEORYX_ROOT),
        tmp.as_path(),
    ] {
        let Ok(rd) = std::fs::read_dir(dir) else { continue };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(p) = run_prefix_of(&name) {
                prefixes.insert(p);
            }
        }
    }
    let mut cleaned = Vec::new();
    for (prefix, pid) in prefixes {
        if !std::path::Path::new(&format!("/proc/{pid}")).exists() {
            remove_leftovers(&prefix);
            // The run's config file handed to its stage processes (`<prefix>config.toml`).
            let _ = std::fs::remove_file(tmp.join(format!("{prefix}config.toml")));
            cleaned.push(prefix);
        }
    }
    cleaned
}

/// `th<pid>_<n>_` at the start of a file name, with its pid.
fn run_prefix_of(name: &str) -> Option<(String, u32)> {
    let rest = name.strip_prefix("th")?;
    let (pid, rest) = rest.split_once('_')?;
    let (n, _) = rest.split_once('_')?;
    let pid: u32 = pid.parse().ok()?;
    n.parse::<u32>().ok()?;
    Some((format!("th{pid}_{n}_"), pid))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_unique_and_valid() {
        let a = unique_prefix();
        let b = unique_prefix();
        assert_ne!(a, b);
        check_prefix(&a).unwrap();
        assert!(check_prefix("bad/prefix").is_err());
        assert!(check_prefix("").is_err());
    }

    #[test]
    fn run_prefix_parsing() {
        assert_eq!(run_prefix_of("th12_3_abc"), Some(("th12_3_".into(), 12)));
        assert_eq!(run_prefix_of("thx_3_abc"), None);
        assert_eq!(run_prefix_of("iox2_foo"), None);
    }

    #[test]
    fn shm_check_reports_too_small() {
        assert!(check_shm_space(1).is_ok());
        match check_shm_space(u64::MAX / 2) {
            Err(IpcError::ShmTooSmall { .. }) => {}
            other => panic!("expected ShmTooSmall, got {other:?}"),
        }
    }

    #[test]
    fn node_lifecycle_leaves_nothing_after_cleanup() {
        let prefix = unique_prefix();
        let config = config_for(&prefix).unwrap();
        {
            let _node = create_node(&config, "t").unwrap();
            assert!(!leftovers(&prefix).is_empty());
        }
        remove_leftovers(&prefix);
        assert!(leftovers(&prefix).is_empty(), "{:?}", leftovers(&prefix));
    }
}
