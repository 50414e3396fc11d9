//! The LLM scorer against a local OpenAI-compatible server, end to end through `trihelper eval`
//! (multi-process runtime): the API key goes from the environment into the `Authorization`
//! header and nowhere else; a rerun with the server stopped is answered from the answer cache
//! and gives the same episodes, asking the same questions in the same order and getting the
//! server's answers to exactly those questions; two runs sharing one cache at the same time leave
//! only whole entries. The server answers each request from a hash of its body, so that a cache
//! that returned another request's answer would change the scores.

mod common;
use common::*;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

const KEY: &str = "sk-e2e-secret-4f9a";

/// The server's answer to a request body: a probability from its FNV-1a hash, 0.05..0.94.
fn answer_for(body: &str) -> String {
    let h = body.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{:.2}", 0.05 + (h % 90) as f64 / 100.0)
}

/// A chat-completions server that answers each request with [`answer_for`] its body; counts the
/// requests and those that carried the right bearer key, and keeps every (body, answer) pair.
/// Stops when `stop` is set (then refuses).
struct Llm {
    url: String,
    requests: Arc<AtomicU64>,
    with_key: Arc<AtomicU64>,
    asked: Arc<Mutex<Vec<(String, String)>>>,
    stop: Arc<AtomicBool>,
}

impl Llm {
    fn start() -> Llm {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        l.set_nonblocking(true).unwrap();
        let url = format!("http://{}/v1/chat/completions", l.local_addr().unwrap());
        let (requests, with_key, stop) = (
            Arc::new(AtomicU64::new(0)),
            Arc::new(AtomicU64::new(0)),
            Arc::new(AtomicBool::new(false)),
        );
        let asked = Arc::new(Mutex::new(Vec::new()));
        let (r, k, s, a) = (requests.clone(), with_key.clone(), stop.clone(), asked.clone());
        std::thread::spawn(move || {
            while !s.load(Ordering::Relaxed) {
                let Ok((mut c, _)) = l.accept() else {
                    std::thread::sleep(std::time::Duration::from_millis(2));
                    continue;
                };
                c.set_nonblocking(false).unwrap();
                let mut req = Vec::new();
                let mut buf = [0u8; 8192];
                while let Ok(n) = c.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    req.extend_from_slice(&buf[..n]);
                    let t = String::from_utf8_lossy(&req).to_string();
                    let Some(p) = t.find("\r\n\r\n") else { continue };
                    let len: usize = t[..p]
                        .lines()
                        .find_map(|h| {
                            h.to_ascii_lowercase()
                                .strip_prefix("content-length:")
                                .map(|v| v.trim().parse().unwrap_or(0))
                        })
                        .unwrap_or(0);
                    if req.len() >= p + 4 + len {
                        break;
                    }
                }
                let text = String::from_utf8_lossy(&req).to_string();
                let request_body = text.split_once("\r\n\r\n").map_or("", |(_, b)| b).to_string();
                let answer = answer_for(&request_body);
                let head = text.to_ascii_lowercase();
                r.fetch_add(1, Ordering::Relaxed);
                if head.contains(&format!("authorization: bearer {}", KEY.to_ascii_lowercase())) {
                    k.fetch_add(1, Ordering::Relaxed);
                }
                let body = format!(
                    r#"{{"choices":[{{"message":{{"role":"assistant","content":"{answer}"}}}}],"usage":{{"total_tokens":7}}}}"#
                );
                a.lock().unwrap().push((request_body, answer));
                let resp = format!("HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len());
                let _ = c.write_all(resp.as_bytes());
            }
        });
        Llm {
            url,
            requests,
            with_key,
            asked,
            stop,
        }
    }
}

impl Drop for Llm {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn eval_http(out: &std::path::Path, url: &str, cache: Option<&std::path::Path>) -> std::process::Command {
    let mut c = eval_cmd(out, 2, 40);
    c.args(["--scorer", "http", "--set", &format!("policy.llm_url={url}")])
        .args(["--set", "policy.llm_api_key_env=TH_E2E_LLM_KEY"])
        .env("TH_E2E_LLM_KEY", KEY);
    if let Some(d) = cache {
        c.args(["--set", &format!("policy.llm_cache_dir={}", d.display())]);
    }
    c
}

fn run(mut c: std::process::Command) -> std::process::Output {
    let o = c.output().expect("start eval");
    assert!(
        o.status.success(),
        "eval failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The episode lines without the endpoint's transport counters (requests, cache hits, tokens:
/// they differ by design between a served and a cached run); `llm_queries`, what the scorer
/// asked, stays.
fn results(out: &std::path::Path) -> Vec<serde_json::Value> {
    const TRANSPORT: [&str; 8] = [
        "requests",
        "cache_hits",
        "retries",
        "timeouts",
        "http_errors",
        "bad_answers",
        "failures",
        "tokens",
    ];
    let mut v = by_index(lines(out));
    for l in &mut v {
        let helpers = l["helpers"].as_object_mut().expect("helpers");
        assert!(helpers.contains_key("llm_queries"), "{helpers:?}");
        helpers.retain(|k, _| !TRANSPORT.iter().any(|t| k == &format!("llm_{t}")));
    }
    v
}

/// The scorer's questions in the order asked (each a request's key) and how each was answered,
/// from the run's `endpoint_calls.jsonl`.
fn calls(out: &std::path::Path) -> Vec<(String, String)> {
    std::fs::read_to_string(out.join("endpoint_calls.jsonl"))
        .expect("endpoint_calls.jsonl")
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("call line");
            (
                v["key"].as_str().expect("key").to_string(),
                v["outcome"].as_str().expect("outcome").to_string(),
            )
        })
        .collect()
}

/// Every cache entry of `dir`, as (request, answer); each must be whole.
fn cache_entries(dir: &std::path::Path) -> Vec<(String, String)> {
    let mut files = Vec::new();
    all_files(dir, &mut files);
    files
        .iter()
        .map(|f| {
            assert!(
                f.extension().is_some_and(|e| e == "json"),
                "stray file {}",
                f.display()
            );
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(f).unwrap())
                .unwrap_or_else(|e| panic!("torn cache entry {}: {e}", f.display()));
            (
                v["request"].as_str().expect("request").to_string(),
                v["answer"].as_str().expect("answer").to_string(),
            )
        })
        .collect()
}

fn all_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        if e.path().is_dir() {
            all_files(&e.path(), out);
        } else {
            out.push(e.path());
        }
    }
}

#[test]
fn the_llm_key_is_sent_and_never_stored_and_a_rerun_comes_from_the_cache() {
    let root = tmpdir("endpoints");
    let llm = Llm::start();
    let first = root.join("first");
    let o = run(eval_http(&first, &llm.url, None));
    let asked = llm.requests.load(Ordering::Relaxed);
    assert!(asked > 0, "the scorer never asked the server");
    assert_eq!(
        llm.with_key.load(Ordering::Relaxed),
        asked,
        "a request without the bearer key"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(first.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["endpoints"]["llm"]["counters"]["requests"], asked);
    assert_eq!(s["endpoints"]["llm"]["counters"]["tokens"], 7 * asked);
    assert!(s["endpoints"]["llm"]["latency_p50_ms"].as_f64().unwrap() > 0.0);
    // The key is in no output file and not on stderr.
    let mut files = Vec::new();
    all_files(&first, &mut files);
    for f in files {
        let bytes = std::fs::read(&f).unwrap();
        assert!(
            !String::from_utf8_lossy(&bytes).contains(KEY),
            "the key is in {}",
            f.display()
        );
    }
    assert!(!String::from_utf8_lossy(&o.stderr).contains(KEY));
    let served = llm.asked.lock().unwrap().clone();
    let distinct: std::collections::BTreeSet<&String> = served.iter().map(|(_, a)| a).collect();
    assert!(
        distinct.len() > 1,
        "the questions all got one answer, so the cache key would go untested: {distinct:?}"
    );
    let first_calls = calls(&first);
    assert_eq!(first_calls.len() as u64, asked, "one call line per request");
    // The cache holds exactly the server's answer to each request it stored.
    let entries = cache_entries(&first.join("llm_cache"));
    assert!(!entries.is_empty());
    for (request, answer) in &entries {
        assert!(
            served.iter().any(|(b, a)| b == request && a == answer),
            "a cache entry the server did not give: {request} -> {answer}"
        );
    }

    // The server stops; a new run that shares the first run's cache gets every answer from it.
    drop(llm);
    std::thread::sleep(std::time::Duration::from_millis(50));
    let second = root.join("second");
    run(eval_http(
        &second,
        "http://127.0.0.1:9/v1/chat/completions",
        Some(&first.join("llm_cache")),
    ));
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(second.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s2["endpoints"]["llm"]["counters"]["requests"], 0, "{s2}");
    assert_eq!(s2["endpoints"]["llm"]["counters"]["failures"], 0, "{s2}");
    assert!(s2["endpoints"]["llm"]["counters"]["cache_hits"].as_u64().unwrap() > 0);
    // The same questions in the same order, each answered by the cache, and the same episodes.
    let second_calls = calls(&second);
    let keys = |c: &[(String, String)]| c.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
    assert_eq!(
        keys(&second_calls),
        keys(&first_calls),
        "the cached run asked other questions"
    );
    assert!(
        second_calls.iter().all(|(_, o)| o == "cache_hit"),
        "{second_calls:?}"
    );
    assert_eq!(
        results(&second),
        results(&first),
        "the cached run took other paths"
    );
    assert_eq!(s2["sr"], s["sr"]);
    assert_eq!(s2["spl"], s["spl"]);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn two_runs_at_once_share_one_cache_without_corrupting_it() {
    let root = tmpdir("endpoints_shared");
    let llm = Llm::start();
    let cache = root.join("cache");
    let a = eval_http(&root.join("a"), &llm.url, Some(&cache))
        .spawn()
        .unwrap();
    let b = eval_http(&root.join("b"), &llm.url, Some(&cache))
        .spawn()
        .unwrap();
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let entries = cache_entries(&cache);
    assert!(!entries.is_empty());
    for (request, answer) in &entries {
        assert_eq!(
            answer,
            &answer_for(request),
            "the entry of {request} holds another answer"
        );
    }
    assert_eq!(results(&root.join("a")), results(&root.join("b")));
    let _ = std::fs::remove_dir_all(&root);
}
