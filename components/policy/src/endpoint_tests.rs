//! Endpoint tests against a scripted local server, plain and TLS (a self-signed certificate
//! made in the test): authentication, retries on 429/5xx with `Retry-After`, timeouts, bad
//! answers, the cache (a hit with the server gone) and concurrent writers sharing one cache.

use super::*;
use crate::answer_cache::{AnswerCache, CacheMode, CallLog};
use crate::http::test_server::{chat_body, read_request, settings};
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};

/// One scripted reply.
#[derive(Clone)]
struct Reply {
    status: u16,
    headers: &'static str,
    body: String,
    delay_ms: u64,
}

fn ok(content: &str) -> Reply {
    Reply {
        status: 200,
        headers: "",
        body: chat_body(content),
        delay_ms: 0,
    }
}

fn status(code: u16, headers: &'static str) -> Reply {
    Reply {
        status: code,
        headers,
        body: "{\"error\":\"busy\"}".into(),
        delay_ms: 0,
    }
}

/// A server that answers its connections with `script` in order (the last reply repeats),
/// recording each request's text.
struct Server {
    url: String,
    requests: Arc<Mutex<Vec<String>>>,
    ca_pem: Option<std::path::PathBuf>,
}

fn respond(s: &mut impl Write, r: &Reply) {
    std::thread::sleep(std::time::Duration::from_millis(r.delay_ms));
    let resp = format!(
        "HTTP/1.1 {} X\r\nContent-Type: application/json\r\n{}Content-Length: {}\r\nConnection: close\r\n\r\n{}",
        r.status,
        r.headers,
        r.body.len(),
        r.body
    );
    let _ = s.write_all(resp.as_bytes());
    let _ = s.flush();
}

impl Server {
    fn start(script: Vec<Reply>, tls: bool) -> Server {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        let requests = Arc::new(Mutex::new(Vec::new()));
        let (server_cfg, ca_pem) = if tls {
            let cert =
                rcgen::generate_simple_self_signed(vec!["127.0.0.1".into(), "localhost".into()]).unwrap();
            let dir = std::env::temp_dir().join(format!("th_tls_{}_{}", std::process::id(), addr.port()));
            std::fs::create_dir_all(&dir).unwrap();
            let pem = dir.join("ca.pem");
            std::fs::write(&pem, cert.cert.pem()).unwrap();
            let der = rustls::pki_types::CertificateDer::from(cert.cert.der().to_vec());
            let key = rustls::pki_types::PrivateKeyDer::try_from(cert.key_pair.serialize_der()).unwrap();
            #[allow(deprecated)]
            let provider = Arc::new(rustls::crypto::ring::default_provider());
            let cfg = rustls::ServerConfig::builder_with_provider(provider)
                .with_safe_default_protocol_versions()
                .unwrap()
                .with_no_client_auth()
                .with_single_cert(vec![der], key)
                .unwrap();
            (Some(Arc::new(cfg)), Some(pem))
        } else {
            (None, None)
        };
        let rec = requests.clone();
        std::thread::spawn(move || {
            for (n, s) in l.incoming().enumerate() {
                let Ok(mut s) = s else { break };
                let r = script[n.min(script.len() - 1)].clone();
                let rec = rec.clone();
                let server_cfg = server_cfg.clone();
                std::thread::spawn(move || match server_cfg {
                    Some(cfg) => {
                        let Ok(conn) = rustls::ServerConnection::new(cfg) else {
                            return;
                        };
                        let mut tls = rustls::StreamOwned::new(conn, s);
                        let req = read_request(&mut tls);
                        rec.lock().unwrap().push(req);
                        respond(&mut tls, &r);
                        tls.conn.send_close_notify();
                        let _ = tls.flush();
                    }
                    None => serve_plain(&mut s, &r, &rec),
                });
            }
        });
        let scheme = if tls { "https" } else { "http" };
        Server {
            url: format!("{scheme}://127.0.0.1:{}/v1/chat/completions", addr.port()),
            requests,
            ca_pem,
        }
    }

    fn requests(&self) -> Vec<String> {
        self.requests.lock().unwrap().clone()
    }
}

fn serve_plain(s: &mut TcpStream, r: &Reply, rec: &Mutex<Vec<String>>) {
    let req = read_request(s);
    rec.lock().unwrap().push(req);
    respond(s, r);
}

fn number(a: &str) -> Option<f32> {
    crate::scorer::parse_probability(a)
}

fn ask(e: &mut Endpoint) -> Result<f32, EndpointFailure> {
    let body = e.body(serde_json::json!([{"role": "user", "content": "p?"}]));
    e.ask(&body, number)
}

fn with_retries(url: &str, retries: u32) -> EndpointSettings {
    EndpointSettings {
        retries,
        backoff_ms: 10,
        budget_ms: 5000,
        ..settings("llm", url, 1000)
    }
}

#[test]
fn sends_the_key_as_bearer_and_never_shows_it() {
    let srv = Server::start(vec![ok("0.4")], false);
    std::env::set_var("TH_TEST_KEY_A", "sk-test-1234567890");
    let mut e = Endpoint::new(EndpointSettings {
        api_key_env: "TH_TEST_KEY_A".into(),
        ..settings("llm", &srv.url, 2000)
    })
    .unwrap();
    assert_eq!(ask(&mut e).unwrap(), 0.4);
    let req = srv.requests().join("\n");
    assert!(
        req.contains("Authorization: Bearer sk-test-1234567890")
            || req.contains("authorization: Bearer sk-test-1234567890"),
        "{req}"
    );
    assert!(
        req.contains("\"temperature\":0.0") && req.contains("\"max_tokens\":16"),
        "{req}"
    );
    assert!(!format!("{e:?}").contains("sk-test"), "the key shows in Debug");
    // A missing variable is a clear setup error naming it, and no key anywhere in it.
    let err = Endpoint::new(EndpointSettings {
        api_key_env: "TH_TEST_KEY_MISSING".into(),
        ..settings("llm", &srv.url, 2000)
    })
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("TH_TEST_KEY_MISSING") && err.contains("export"),
        "{err}"
    );
    let bad = Endpoint::new(settings("llm", "ftp://x/y", 100))
        .unwrap_err()
        .to_string();
    assert!(bad.contains("not an http:// or https:// URL"), "{bad}");
}

#[test]
fn https_with_a_self_signed_certificate() {
    let srv = Server::start(vec![ok("0.75")], true);
    // Without the certificate the connection is refused (Mozilla's roots do not know it).
    let mut untrusted = Endpoint::new(settings("llm", &srv.url, 2000)).unwrap();
    assert!(matches!(
        ask(&mut untrusted),
        Err(EndpointFailure::Connection { .. })
    ));
    let mut e = Endpoint::new(EndpointSettings {
        ca_file: srv.ca_pem.as_ref().unwrap().display().to_string(),
        ..settings("llm", &srv.url, 2000)
    })
    .unwrap();
    assert_eq!(ask(&mut e).unwrap(), 0.75);
}

#[test]
fn retries_429_and_5xx_with_retry_after_then_answers() {
    let srv = Server::start(
        vec![status(429, "Retry-After: 0\r\n"), status(503, ""), ok("0.6")],
        false,
    );
    let mut e = Endpoint::new(with_retries(&srv.url, 3)).unwrap();
    assert_eq!(ask(&mut e).unwrap(), 0.6);
    assert_eq!(srv.requests().len(), 3);
    assert_eq!(
        (e.counters.retries, e.counters.http_errors, e.counters.failures),
        (2, 2, 0)
    );
    // Retries are bounded: an endpoint that keeps failing ends in the fallback.
    let srv = Server::start(vec![status(500, "")], false);
    let mut e = Endpoint::new(with_retries(&srv.url, 2)).unwrap();
    assert!(matches!(
        ask(&mut e),
        Err(EndpointFailure::Status {
            status: 500,
            attempts: 3,
            ..
        })
    ));
    assert_eq!(e.counters.failures, 1);
    // A 4xx other than 408/429 is not retried.
    let srv = Server::start(vec![status(401, "")], false);
    let mut e = Endpoint::new(with_retries(&srv.url, 2)).unwrap();
    assert!(matches!(
        ask(&mut e),
        Err(EndpointFailure::Status {
            status: 401,
            attempts: 1,
            ..
        })
    ));
}

#[test]
fn a_long_retry_after_that_passes_the_budget_ends_the_query() {
    let srv = Server::start(vec![status(429, "Retry-After: 30\r\n"), ok("0.6")], false);
    let mut e = Endpoint::new(EndpointSettings {
        budget_ms: 500,
        ..with_retries(&srv.url, 3)
    })
    .unwrap();
    let t0 = std::time::Instant::now();
    assert!(matches!(
        ask(&mut e),
        Err(EndpointFailure::Status { status: 429, .. })
    ));
    assert!(t0.elapsed() < std::time::Duration::from_secs(2));
}

#[test]
fn timeouts_and_bad_answers_are_counted_and_end_in_the_fallback() {
    let slow = Reply {
        delay_ms: 800,
        ..ok("0.5")
    };
    let srv = Server::start(vec![slow], false);
    let mut e = Endpoint::new(EndpointSettings {
        timeout_ms: 150,
        budget_ms: 400,
        ..with_retries(&srv.url, 1)
    })
    .unwrap();
    assert!(matches!(ask(&mut e), Err(EndpointFailure::Timeout { .. })));
    assert!(e.counters.timeouts >= 1);
    let html = Reply {
        body: "<html>gateway</html>".into(),
        ..ok("")
    };
    let srv = Server::start(vec![html, ok("no idea"), ok("0.9")], false);
    let mut e = Endpoint::new(with_retries(&srv.url, 1)).unwrap();
    assert!(matches!(
        ask(&mut e),
        Err(EndpointFailure::BadAnswer { attempts: 2, .. })
    ));
    assert_eq!(e.counters.bad_answers, 2);
    let big = Reply {
        body: format!("{{\"x\":\"{}\"}}", "a".repeat(3 << 20)),
        ..ok("")
    };
    let srv = Server::start(vec![big], false);
    let mut e = Endpoint::new(settings("llm", &srv.url, 3000)).unwrap();
    assert!(matches!(ask(&mut e), Err(EndpointFailure::BadAnswer { .. })));
}

#[test]
fn the_cache_answers_a_rerun_with_the_server_gone_and_logs_every_call() {
    let dir = std::env::temp_dir().join(format!("th_cache_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let log = dir.join("calls.jsonl");
    let srv = Server::start(vec![ok("0.3")], false);
    let s = EndpointSettings {
        cache: CacheMode::Readwrite,
        cache_dir: dir.join("cache").display().to_string(),
        call_log: log.display().to_string(),
        ..settings("llm", &srv.url, 2000)
    };
    let mut e = Endpoint::new(s.clone()).unwrap();
    assert_eq!(ask(&mut e).unwrap(), 0.3);
    assert_eq!(e.counters.cache_hits, 0);
    // The same request again, with nothing listening at the URL any more.
    let gone = EndpointSettings {
        url: "http://127.0.0.1:9/v1/chat/completions".into(),
        ..s.clone()
    };
    let mut e2 = Endpoint::new(gone.clone()).unwrap();
    assert_eq!(ask(&mut e2).unwrap(), 0.3);
    assert_eq!((e2.counters.cache_hits, e2.counters.requests), (1, 0));
    // `off` ignores the cache; another model is another request.
    let mut off = Endpoint::new(EndpointSettings {
        cache: CacheMode::Off,
        ..gone.clone()
    })
    .unwrap();
    assert!(ask(&mut off).is_err());
    let mut other = Endpoint::new(EndpointSettings {
        model: "other".into(),
        ..gone
    })
    .unwrap();
    assert!(ask(&mut other).is_err());
    let calls = CallLog::read(&log);
    let outcomes: Vec<&str> = calls.iter().map(|c| c.outcome.as_str()).collect();
    assert_eq!(outcomes, ["ok", "cache_hit", "connection", "connection"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn concurrent_writers_share_one_cache_without_torn_entries() {
    let dir = std::env::temp_dir().join(format!("th_cache_conc_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.display().to_string();
    let threads: Vec<_> = (0..8)
        .map(|t| {
            let d = d.clone();
            std::thread::spawn(move || {
                let c = AnswerCache::open(&d, CacheMode::Readwrite).unwrap();
                for i in 0..200 {
                    // Half the keys are shared by every thread, half are its own.
                    let req = if i % 2 == 0 {
                        format!("req {i}")
                    } else {
                        format!("req {t} {i}")
                    };
                    let key = AnswerCache::key(&req);
                    c.put(&key, &req, &format!("answer to {req}"));
                    let got = c.get(&key).expect("a stored entry reads back");
                    assert_eq!(got, format!("answer to {req}"));
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
    let c = AnswerCache::open(&d, CacheMode::Read).unwrap();
    for i in (0..200).step_by(2) {
        let req = format!("req {i}");
        assert_eq!(
            c.get(&AnswerCache::key(&req)).as_deref(),
            Some(format!("answer to {req}").as_str())
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
