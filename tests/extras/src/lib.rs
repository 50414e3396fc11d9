//! How a test asks for an optional extra: the detector models, the text model, the Sweet Home
//! 3D furniture catalog, a Python with the bridge packages, a tmpfs mount.
//!
//! [`need`] returns whether the extra is there. When it is not:
//! * with `TRIHELPER_REQUIRE_EXTRAS=1` (which `.ci/run` exports) the test fails at once, naming
//!   what is missing and how to install it, so that a broken install step cannot turn into a
//!   green CI;
//! * otherwise the test is skipped: the caller returns early, and when the test binary exits it
//!   prints one line to stderr that lists every test it skipped and why (the test harness
//!   captures what a passing test prints, so a per-test note would never be seen).
//!
//! Dev-only: no product crate depends on it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, Once};

/// The switch that turns every skip into a failure.
pub const REQUIRE_ENV: &str = "TRIHELPER_REQUIRE_EXTRAS";

/// An optional extra: what it is and how to get it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Extra {
    pub what: &'static str,
    pub fix: &'static str,
}

/// NanoDet and CenterNet as ONNX and the ONNX Runtime library.
pub const DETECTOR: Extra = Extra {
    what: "the COCO detector models and ONNX Runtime (models/detector, models/onnxruntime)",
    fix: "run `bash scripts/fetch_models.sh --detector`",
};
/// The all-MiniLM-L6-v2 text model.
pub const TEXT_MODEL: Extra = Extra {
    what: "the all-MiniLM-L6-v2 text model (models/all-minilm-l6-v2)",
    fix: "run `bash scripts/fetch_models.sh`",
};
/// The `minilm` cargo feature of th-policy.
pub const MINILM_FEATURE: Extra = Extra {
    what: "the `minilm` cargo feature",
    fix: "run the tests with `--all-features`",
};
/// Debian's Sweet Home 3D furniture catalog.
pub const FURNITURE: Extra = Extra {
    what: "the Sweet Home 3D furniture catalog (/usr/share/sweethome3d/furniture)",
    fix: "run `apt-get install sweethome3d-furniture` (or `bash .ci/setup-apt.sh`)",
};
/// A Python that imports the bridge package's dependencies and `mcap`.
pub const PYTHON: Extra = Extra {
    what: "a Python with iceoryx2, numpy, mcap and zstandard",
    fix:
        "make a venv with `pip install mcap zstandard lz4 iceoryx2==0.10.0 numpy './bridges/python[replay]'` \
          and set TRIHELPER_PYTHON to its python (`.ci/run` does both)",
};
/// Mounting a tmpfs (storage-fault tests).
pub const TMPFS: Extra = Extra {
    what: "permission to mount a tmpfs",
    fix: "run the tests as root (CI does), or in a user namespace that may mount",
};

/// The repository root (this crate lives in `tests/extras`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Whether the detector files of `scripts/fetch_models.sh --detector` are in the repository.
pub fn detector_models_present() -> bool {
    let r = repo_root();
    r.join("models/detector/nanodet.onnx").is_file()
        && r.join("models/detector/centernet.onnx").is_file()
        && r.join("models/onnxruntime").is_dir()
}

/// Whether `TRIHELPER_REQUIRE_EXTRAS` asks for every extra.
pub fn required() -> bool {
    std::env::var(REQUIRE_ENV).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Whether `extra` is there for `test` (`present`). When it is not: a panic under
/// `TRIHELPER_REQUIRE_EXTRAS=1`, else a skip to be listed at exit; either way `false` means the
/// caller must not go on.
pub fn need(extra: Extra, present: bool, test: &str) -> bool {
    check(extra, present, test, required())
}

fn check(extra: Extra, present: bool, test: &str, required: bool) -> bool {
    if present {
        return true;
    }
    assert!(
        !required,
        "{test}: {} is missing and {REQUIRE_ENV}=1 requires it: {}",
        extra.what, extra.fix
    );
    record(Skip {
        test: test.to_string(),
        extra,
    });
    false
}

/// One skipped test.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Skip {
    test: String,
    extra: Extra,
}

static SKIPS: Mutex<Vec<Skip>> = Mutex::new(Vec::new());
static AT_EXIT: Once = Once::new();

fn record(s: Skip) {
    SKIPS.lock().unwrap_or_else(|e| e.into_inner()).push(s);
    AT_EXIT.call_once(|| {
        // SAFETY: `atexit` only stores the pointer to a plain `extern "C"` function without
        // arguments; the function stays valid for the life of the process.
        let rc = unsafe { libc::atexit(print_summary) };
        if rc != 0 {
            // No exit hook: say it now, once, instead of at the end.
            let _ = writeln!(std::io::stderr(), "{}", summary_line(&skips()));
        }
    });
}

fn skips() -> Vec<Skip> {
    SKIPS.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

extern "C" fn print_summary() {
    let s = skips();
    if !s.is_empty() {
        // Written to the process's stderr, past the harness's capture.
        let _ = writeln!(std::io::stderr(), "{}", summary_line(&s));
    }
}

/// "skipped N test(s) (set TRIHELPER_REQUIRE_EXTRAS=1 to fail instead): WHAT (FIX): a, b; ...",
/// grouped by extra in the order first met.
fn summary_line(skips: &[Skip]) -> String {
    let mut groups: Vec<(Extra, Vec<&str>)> = Vec::new();
    for s in skips {
        match groups.iter_mut().find(|(e, _)| *e == s.extra) {
            Some((_, tests)) => tests.push(&s.test),
            None => groups.push((s.extra, vec![&s.test])),
        }
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(e, tests)| format!("{} missing ({}): {}", e.what, e.fix, tests.join(", ")))
        .collect();
    format!(
        "skipped {} test(s) for want of optional extras (set {REQUIRE_ENV}=1 to fail instead): {}",
        skips.len(),
        parts.join("; ")
    )
}

/// The name of the function this is used in (a test's name, for [`need`]).
#[macro_export]
macro_rules! test_name {
    () => {{
        fn here() {}
        let full = ::std::any::type_name_of_val(&here);
        let full = full.strip_suffix("::here").unwrap_or(full);
        full.rsplit("::").next().unwrap_or(full)
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_groups_tests_by_what_they_miss() {
        let s = |t: &str, e| Skip {
            test: t.into(),
            extra: e,
        };
        let line = summary_line(&[s("a", DETECTOR), s("b", PYTHON), s("c", DETECTOR)]);
        assert!(line.starts_with("skipped 3 test(s)"), "{line}");
        assert!(
            line.contains(&format!("{} missing ({}): a, c", DETECTOR.what, DETECTOR.fix)),
            "{line}"
        );
        assert!(line.contains(": b"), "{line}");
        assert_eq!(line.lines().count(), 1);
    }

    #[test]
    fn a_missing_extra_is_a_skip_unless_required() {
        assert!(check(TMPFS, true, "present", true));
        assert!(!check(TMPFS, false, "absent", false));
        let s = skips();
        assert!(s.iter().any(|s| s.test == "absent" && s.extra == TMPFS), "{s:?}");
        assert!(!s.iter().any(|s| s.test == "present"));
        // The skip was made up: keep it out of this binary's exit line.
        SKIPS
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|s| s.test != "absent");
    }

    #[test]
    fn test_name_is_the_enclosing_function() {
        assert_eq!(crate::test_name!(), "test_name_is_the_enclosing_function");
    }

    #[test]
    #[should_panic(expected = "TRIHELPER_REQUIRE_EXTRAS=1 requires it")]
    fn a_missing_extra_fails_when_required() {
        check(DETECTOR, false, "required", true);
    }
}
