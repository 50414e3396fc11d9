//! docs/cluster.md's job-array scripts, run locally: three shards through the Slurm script and
//! through the Kubernetes index variable, merged with `merge.sh`, give the summary of one
//! unsharded run. The Kubernetes manifest is checked to run the same shard script.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};

const SHARDS: u32 = 3;
const ARGS: [&str; 8] = [
    "--episodes",
    "6",
    "--transport",
    "sequential",
    "--mode",
    "lockstep",
    "--set",
    "world.max_steps=40",
];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn script(name: &str, out: &Path, env: &[(&str, String)]) -> std::process::Output {
    let mut c = Command::new("bash");
    c.current_dir(root())
        .arg(format!("scripts/cluster/{name}"))
        .args(ARGS)
        .env("OUT", out)
        .env("SHARDS", SHARDS.to_string())
        .env("TRIHELPER", exe())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("SHARD_INDEX")
        .stdin(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run bash")
}

fn ok(o: &std::process::Output, what: &str) {
    assert!(
        o.status.success(),
        "{what} failed: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn slurm_and_kubernetes_shards_merge_to_the_unsharded_summary() {
    let dir = tmpdir("cluster");
    let whole = dir.join("whole");
    let o = Command::new(exe())
        .current_dir(root())
        .args(["eval", "--quiet"])
        .args(ARGS)
        .arg("--out")
        .arg(&whole)
        .output()
        .expect("start trihelper");
    ok(&o, "unsharded eval");

    let slurm = dir.join("slurm");
    for k in 1..=SHARDS {
        let o = script(
            "slurm-eval.sbatch",
            &slurm,
            &[("SLURM_ARRAY_TASK_ID", k.to_string())],
        );
        ok(&o, &format!("slurm task {k}"));
    }
    let k8s = dir.join("k8s");
    for i in 0..SHARDS {
        let o = script("eval-shard.sh", &k8s, &[("JOB_COMPLETION_INDEX", i.to_string())]);
        ok(&o, &format!("kubernetes index {i}"));
    }
    for out in [&slurm, &k8s] {
        for k in 1..=SHARDS {
            let n = lines(&out.join(format!("shard-{k}"))).len();
            assert_eq!(n, 2, "{}: shard {k} has {n} episodes, not 2", out.display());
        }
        let o = script("merge.sh", out, &[]);
        ok(&o, "merge.sh");
        assert_eq!(summary(&out.join("all")), summary(&whole), "{}", out.display());
        assert_eq!(by_index(lines(&out.join("all"))), by_index(lines(&whole)));
    }

    // A shard number outside 1..N is refused with a message.
    let bad = script("eval-shard.sh", &dir.join("bad"), &[("SHARD_INDEX", "4".into())]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("outside 1..3"));

    // The manifest runs the same script as an indexed Job with as many completions as shards.
    let yaml = std::fs::read_to_string(root().join("scripts/cluster/k8s-eval-job.yaml")).unwrap();
    assert!(yaml.contains("completionMode: Indexed"));
    assert!(yaml.contains(r#"command: ["bash", "scripts/cluster/eval-shard.sh"]"#));
    let field = |key: &str| -> String {
        let line = yaml
            .lines()
            .skip_while(|l| !l.contains(key))
            .nth(if key == "name: SHARDS" { 1 } else { 0 })
            .unwrap_or_else(|| panic!("manifest has no {key}"));
        line.split(':')
            .nth(1)
            .unwrap()
            .trim()
            .trim_matches('"')
            .to_string()
    };
    assert_eq!(
        field("completions:"),
        field("name: SHARDS"),
        "completions must equal SHARDS"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
