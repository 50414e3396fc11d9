//! Storage faults on the output folder of `trihelper eval`: a read-only file system and a disk
//! that fills up during the run. Both give a clear error that names the folder; episodes already
//! written stay intact and a rerun resumes. The folders are small tmpfs mounts made by the test.
//! Mounting needs root, as in CI: without it the read-only case is checked on a folder without
//! write permission and the full-disk case is skipped, both listed at exit; under
//! `TRIHELPER_REQUIRE_EXTRAS=1` (`.ci/run`) a failed mount fails the tests instead.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A tmpfs mounted for the test, unmounted when dropped.
struct Mount(PathBuf);

impl Mount {
    fn tmpfs(at: &Path, options: &str) -> Option<Mount> {
        std::fs::create_dir_all(at).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(at)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        ok.then(|| Mount(at.to_path_buf()))
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_read_only_output_folder_is_a_clear_error_naming_it() {
    let root = tmpdir("storage_ro");
    let dir = root.join("ro");
    let _m = Mount::tmpfs(&dir, "ro,size=64k");
    if !th_extras::need(
        th_extras::TMPFS,
        _m.is_some(),
        "a_read_only_output_folder_is_a_clear_error_naming_it (read-only tmpfs; checked on a folder without write permission instead)",
    ) {
        std::fs::create_dir_all(&dir).unwrap();
        let mut p = std::fs::metadata(&dir).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut p, 0o555);
        std::fs::set_permissions(&dir, p).unwrap();
    }
    let out = dir.join("out");
    let r = eval(&out, 1, 20);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{e}");
    assert!(
        e.contains(&dir.display().to_string()),
        "the error does not name the folder: {e}"
    );
    assert!(
        e.contains("use another --out"),
        "the error does not say what to do: {e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn a_full_disk_keeps_the_written_episodes_and_the_rerun_resumes() {
    let root = tmpdir("storage_full");
    let reference = root.join("reference");
    let r = eval(&reference, 3, 40);
    assert!(r.status.success(), "reference run failed: {}", stderr(&r));

    let disk = root.join("disk");
    let m = Mount::tmpfs(&disk, "size=2m");
    if !th_extras::need(th_extras::TMPFS, m.is_some(), th_extras::test_name!()) {
        return;
    }
    let out = disk.join("out");
    let mut child = eval_cmd(&out, 3, 40).spawn().expect("start eval");
    // Once the first episode is on disk, fill the disk: the next append must fail.
    let t0 = Instant::now();
    while lines_len(&out) == 0 {
        assert!(t0.elapsed() < Duration::from_secs(300), "no episode written");
        assert!(
            child.try_wait().unwrap().is_none(),
            "eval ended before its first episode"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let filler = disk.join("filler");
    fill(&filler);
    let o = child.wait_with_output().expect("wait eval");
    let e = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "eval did not fail on the full disk: {e}"
    );
    assert!(
        e.contains(&out.display().to_string()),
        "the error does not name the folder: {e}"
    );
    assert!(
        e.contains("is full"),
        "the error does not say the disk is full: {e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    let kept = lines(&out);
    assert!(!kept.is_empty(), "the episodes written before are gone");
    let want = by_index(lines(&reference));
    for l in &kept {
        let i = l["index"].as_u64().unwrap() as usize;
        assert_eq!(l, &want[i], "episode {i} changed");
    }
    // Free the disk and rerun: the run resumes and matches the uninterrupted one.
    std::fs::remove_file(&filler).unwrap();
    let r = eval(&out, 3, 40);
    assert!(r.status.success(), "the resumed run failed: {}", stderr(&r));
    assert_eq!(by_index(lines(&out)), want);
    assert_eq!(summary(&out), summary(&reference));
}

fn lines_len(out: &Path) -> usize {
    std::fs::read_to_string(out.join("episodes.jsonl"))
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// Writes `path` until the file system is full.
fn fill(path: &Path) {
    use std::io::Write;
    let mut f = std::fs::File::create(path).expect("create filler");
    let block = vec![0u8; 64 * 1024];
    while f.write_all(&block).is_ok() {}
    let _ = f.flush();
}
