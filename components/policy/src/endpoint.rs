//! One OpenAI-compatible chat endpoint (the LLM scorer's or the VLM verifier's): http or https
//! through one pooled [`ureq::Agent`], an API key read from an environment variable, bounded
//! retries with backoff (honouring `Retry-After`) inside a per-query budget, the on-disk answer
//! cache and per-episode counters. `docs/endpoints.md` describes the behaviour for users.

use crate::answer_cache::{AnswerCache, CacheMode, CallLog, CallRecord};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Everything that configures one endpoint (from the `[policy] llm_*` or `vlm_*` keys).
#[derive(Debug, Clone, PartialEq)]
pub struct EndpointSettings {
    /// `llm` or `vlm`: the counters' prefix and the call log's endpoint name.
    pub name: &'static str,
    pub url: String,
    pub model: String,
    /// Environment variable holding the API key (`Authorization: Bearer`); empty: no key.
    pub api_key_env: String,
    pub temperature: f64,
    pub max_tokens: u32,
    /// Timeout of one request, ms.
    pub timeout_ms: u64,
    /// Retries after the first attempt.
    pub retries: u32,
    /// First retry backoff, ms; doubles per retry (a longer `Retry-After` wins).
    pub backoff_ms: u64,
    /// Whole query, all attempts and waits included, ms.
    pub budget_ms: u64,
    /// PEM file of extra root certificates (a self-signed local server); empty: Mozilla's roots.
    pub ca_file: String,
    pub cache: CacheMode,
    /// Answer cache folder (shared by both endpoints); empty: no cache.
    pub cache_dir: String,
    /// JSON-lines log of every query (latency, tokens, outcome); empty: none.
    pub call_log: String,
}

/// Why an endpoint could not be set up. The messages never contain the key.
#[derive(Debug, thiserror::Error)]
pub enum EndpointSetupError {
    #[error("[policy] {name}_url {url:?} is not an http:// or https:// URL; write e.g. https://host/v1/chat/completions")]
    BadUrl { name: &'static str, url: String },
    #[error("[policy] {name}_api_key_env names {var}, which is not set or empty; export {var}=<your key> (keys are never read from config files)")]
    MissingKey { name: &'static str, var: String },
    #[error("[policy] {name}_ca_file {path}: {why}; give a PEM file of the server's certificate or CA")]
    CaFile {
        name: &'static str,
        path: String,
        why: String,
    },
    #[error("answer cache {dir}: {why}; set [policy] llm_cache_dir to a writable folder or --llm-cache off")]
    Cache { dir: String, why: String },
}

/// Why a query gave no usable answer (after its retries): the caller then falls back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EndpointFailure {
    #[error("timed out ({attempts} attempts within {budget_ms} ms)")]
    Timeout { attempts: u32, budget_ms: u64 },
    #[error("HTTP {status} after {attempts} attempts: {body}")]
    Status {
        status: u16,
        attempts: u32,
        body: String,
    },
    #[error("connection failed after {attempts} attempts: {why}")]
    Connection { attempts: u32, why: String },
    #[error("unusable answer after {attempts} attempts: {answer:?}")]
    BadAnswer { attempts: u32, answer: String },
}

/// Counters of one endpoint for the current episode (they go into `episodes.jsonl`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EndpointCounters {
    /// Queries answered (from the cache or the endpoint).
    pub queries: u64,
    /// HTTP requests sent (attempts, retries included).
    pub requests: u64,
    pub cache_hits: u64,
    pub retries: u64,
    pub timeouts: u64,
    /// 429 and 5xx answers (retried) and other non-2xx answers.
    pub http_errors: u64,
    /// Bodies without a chat answer, or answers the caller could not use.
    pub bad_answers: u64,
    /// Queries that ended in the caller's fallback.
    pub failures: u64,
    /// Tokens the endpoint reported (`usage.total_tokens`).
    pub tokens: u64,
}

impl EndpointCounters {
    /// `(name, value)` pairs with the endpoint's prefix, e.g. `llm_cache_hits`.
    pub fn named(&self, prefix: &str) -> Vec<(String, u64)> {
        [
            ("requests", self.requests),
            ("cache_hits", self.cache_hits),
            ("retries", self.retries),
            ("timeouts", self.timeouts),
            ("http_errors", self.http_errors),
            ("bad_answers", self.bad_answers),
            ("failures", self.failures),
            ("tokens", self.tokens),
        ]
        .into_iter()
        .map(|(k, v)| (format!("{prefix}_{k}"), v))
        .collect()
    }
}

/// An API key; its `Debug` never shows it.
#[derive(Clone)]
struct Secret(String);

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Secret(***)")
    }
}

/// The chat endpoint client.
pub struct Endpoint {
    settings: EndpointSettings,
    agent: ureq::Agent,
    key: Option<Secret>,
    cache: Option<AnswerCache>,
    log: Option<CallLog>,
    pub counters: EndpointCounters,
}

impl std::fmt::Debug for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Endpoint")
            .field("settings", &self.settings)
            .field("key", &self.key)
            .finish()
    }
}

/// One attempt's result.
enum Attempt {
    Answer {
        content: String,
        tokens: u64,
    },
    /// Retry after at least this long (429/5xx with or without `Retry-After`, timeouts,
    /// connection errors, unusable answers).
    Retry {
        failure: EndpointFailure,
        after: Option<Duration>,
    },
    /// Not worth retrying (4xx other than 408/429).
    Fatal(EndpointFailure),
}

/// Largest body read from an endpoint; a bigger one is a bad answer.
const MAX_BODY: u64 = 1 << 20;

impl Endpoint {
    /// Builds the client: checks the URL, reads the key from its variable, loads extra roots.
    pub fn new(settings: EndpointSettings) -> Result<Endpoint, EndpointSetupError> {
        let name = settings.name;
        let url = settings.url.trim();
        let https = url.starts_with("https://");
        if !(https || url.starts_with("http://")) || url.len() < 10 {
            return Err(EndpointSetupError::BadUrl {
                name,
                url: settings.url.clone(),
            });
        }
        let key = match settings.api_key_env.trim() {
            "" => None,
            var => match std::env::var(var) {
                Ok(k) if !k.trim().is_empty() => Some(Secret(k.trim().to_string())),
                _ => {
                    return Err(EndpointSetupError::MissingKey {
                        name,
                        var: var.to_string(),
                    })
                }
            },
        };
        let roots = if settings.ca_file.is_empty() {
            ureq::tls::RootCerts::WebPki
        } else {
            let ca = |why: String| EndpointSetupError::CaFile {
                name,
                path: settings.ca_file.clone(),
                why,
            };
            let pem = std::fs::read(&settings.ca_file).map_err(|e| ca(e.to_string()))?;
            let cert = ureq::tls::Certificate::from_pem(&pem).map_err(|e| ca(e.to_string()))?;
            ureq::tls::RootCerts::new_with_certs(&[cert])
        };
        // ring is deprecated only for lacking post-quantum key exchange (docs/endpoints.md).
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let tls = ureq::tls::TlsConfig::builder()
            .provider(ureq::tls::TlsProvider::Rustls)
            .root_certs(roots)
            .unversioned_rustls_crypto_provider(provider)
            .build();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(Duration::from_millis(settings.timeout_ms.max(1))))
            .http_status_as_error(false)
            .tls_config(tls)
            .build()
            .into();
        let cache = match (settings.cache, settings.cache_dir.is_empty()) {
            (CacheMode::Off, _) | (_, true) => None,
            (mode, false) => Some(AnswerCache::open(&settings.cache_dir, mode).map_err(|why| {
                EndpointSetupError::Cache {
                    dir: settings.cache_dir.clone(),
                    why,
                }
            })?),
        };
        let log = (!settings.call_log.is_empty()).then(|| CallLog::new(&settings.call_log));
        Ok(Endpoint {
            settings,
            agent,
            key,
            cache,
            log,
            counters: EndpointCounters::default(),
        })
    }

    pub fn url(&self) -> &str {
        &self.settings.url
    }

    pub fn settings(&self) -> &EndpointSettings {
        &self.settings
    }

    /// Clears the per-episode counters.
    pub fn reset_counters(&mut self) {
        self.counters = EndpointCounters::default();
    }

    /// The request body: model, temperature, max tokens and `messages`.
    pub fn body(&self, messages: serde_json::Value) -> serde_json::Value {
        serde_json::json!({
            "model": self.settings.model,
            "temperature": self.settings.temperature,
            "max_tokens": self.settings.max_tokens,
            "messages": messages,
        })
    }

    /// Sends `body` and returns what `parse` makes of the answer: from the cache when it holds
    /// this exact request, else from the endpoint with retries inside the budget. An answer
    /// `parse` rejects counts as a bad answer and is retried. Every failure is counted.
    pub fn ask<T>(
        &mut self,
        body: &serde_json::Value,
        parse: impl Fn(&str) -> Option<T>,
    ) -> Result<T, EndpointFailure> {
        let t0 = Instant::now();
        self.counters.queries += 1;
        let text = body.to_string();
        let key = AnswerCache::key(&text);
        if let Some(cached) = self.cache.as_ref().and_then(|c| c.get(&key)) {
            if let Some(v) = parse(&cached) {
                self.counters.cache_hits += 1;
                self.log_call(&key, "cache_hit", 0, t0, 0);
                return Ok(v);
            }
        }
        let r = self.query(&text, &parse);
        let (outcome, attempts, tokens) = match &r {
            Ok((_, content, attempts, tokens)) => {
                if let Some(c) = self.cache.as_ref() {
                    c.put(&key, &text, content);
                }
                ("ok", *attempts, *tokens)
            }
            Err(f) => {
                self.counters.failures += 1;
                let attempts = match f {
                    EndpointFailure::Timeout { attempts, .. }
                    | EndpointFailure::Status { attempts, .. }
                    | EndpointFailure::Connection { attempts, .. }
                    | EndpointFailure::BadAnswer { attempts, .. } => *attempts,
                };
                (failure_name(f), attempts, 0)
            }
        };
        self.log_call(&key, outcome, attempts, t0, tokens);
        r.map(|(v, ..)| v)
    }

    fn log_call(&self, key: &str, outcome: &str, attempts: u32, t0: Instant, tokens: u64) {
        if let Some(log) = &self.log {
            log.append(&CallRecord {
                endpoint: self.settings.name.to_string(),
                key: key[..16.min(key.len())].to_string(),
                outcome: outcome.to_string(),
                attempts,
                latency_ms: th_types::clock::ms_since(t0),
                tokens,
            });
        }
    }

    /// Attempts until an answer `parse` accepts, a fatal error, or the budget or retries run out.
    #[allow(clippy::type_complexity)]
    fn query<T>(
        &mut self,
        text: &str,
        parse: &impl Fn(&str) -> Option<T>,
    ) -> Result<(T, String, u32, u64), EndpointFailure> {
        let t0 = Instant::now();
        let budget = Duration::from_millis(self.settings.budget_ms.max(1));
        let mut attempt = 0u32;
        loop {
            attempt += 1;
            self.counters.requests += 1;
            let failure = match self.attempt(text, attempt, budget.saturating_sub(t0.elapsed())) {
                Attempt::Answer { content, tokens } => {
                    self.counters.tokens += tokens;
                    match parse(&content) {
                        Some(v) => return Ok((v, content, attempt, tokens)),
                        None => {
                            self.counters.bad_answers += 1;
                            (
                                EndpointFailure::BadAnswer {
                                    attempts: attempt,
                                    answer: content.chars().take(200).collect(),
                                },
                                None,
                            )
                        }
                    }
                }
                Attempt::Retry { failure, after } => (failure, after),
                Attempt::Fatal(f) => return Err(f),
            };
            let (failure, after) = failure;
            let backoff = Duration::from_millis(
                self.settings
                    .backoff_ms
                    .saturating_mul(1u64 << (attempt - 1).min(16)),
            );
            let wait = after.map_or(backoff, |a| a.max(backoff));
            // The next attempt must fit in the budget with at least a tenth of a timeout to run.
            let next_start = t0.elapsed() + wait;
            let min_run = Duration::from_millis(self.settings.timeout_ms / 10 + 1);
            if attempt > self.settings.retries || next_start + min_run > budget {
                return Err(failure);
            }
            self.counters.retries += 1;
            tracing::debug!(endpoint = self.settings.name, attempt, wait_ms = wait.as_millis() as u64, %failure, "retrying");
            std::thread::sleep(wait);
        }
    }

    fn attempt(&mut self, text: &str, attempt: u32, left: Duration) -> Attempt {
        let timeout =
            Duration::from_millis(self.settings.timeout_ms.max(1)).min(left.max(Duration::from_millis(1)));
        let mut req = self
            .agent
            .post(self.settings.url.trim())
            .header("Content-Type", "application/json")
            .config()
            .timeout_global(Some(timeout))
            .build();
        if let Some(k) = &self.key {
            req = req.header("Authorization", &format!("Bearer {}", k.0));
        }
        let mut resp = match req.send(text) {
            Ok(r) => r,
            Err(e) => return self.transport_failure(e, attempt),
        };
        let status = resp.status().as_u16();
        let retry_after = resp
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(|s| Duration::from_secs_f64(s.min(60.0)));
        let body = match resp.body_mut().with_config().limit(MAX_BODY).read_to_string() {
            Ok(b) => b,
            Err(e) => return self.transport_failure(e, attempt),
        };
        if !(200..300).contains(&status) {
            self.counters.http_errors += 1;
            let failure = EndpointFailure::Status {
                status,
                attempts: attempt,
                body: body.chars().take(200).collect(),
            };
            return if status == 429 || status == 408 || status >= 500 {
                Attempt::Retry {
                    failure,
                    after: retry_after,
                }
            } else {
                Attempt::Fatal(failure)
            };
        }
        match crate::http::chat_content(&body) {
            Some(content) => Attempt::Answer {
                content,
                tokens: crate::http::usage_tokens(&body),
            },
            None => {
                self.counters.bad_answers += 1;
                Attempt::Retry {
                    failure: EndpointFailure::BadAnswer {
                        attempts: attempt,
                        answer: body.chars().take(200).collect(),
                    },
                    after: None,
                }
            }
        }
    }

    fn transport_failure(&mut self, e: ureq::Error, attempt: u32) -> Attempt {
        let timeout = matches!(e, ureq::Error::Timeout(_))
            || matches!(&e, ureq::Error::Io(io) if io.kind() == std::io::ErrorKind::TimedOut);
        let failure = if timeout {
            self.counters.timeouts += 1;
            EndpointFailure::Timeout {
                attempts: attempt,
                budget_ms: self.settings.budget_ms,
            }
        } else if matches!(e, ureq::Error::BodyExceedsLimit(_)) {
            self.counters.bad_answers += 1;
            EndpointFailure::BadAnswer {
                attempts: attempt,
                answer: format!("a body over {MAX_BODY} bytes"),
            }
        } else {
            EndpointFailure::Connection {
                attempts: attempt,
                why: e.to_string(),
            }
        };
        Attempt::Retry { failure, after: None }
    }
}

fn failure_name(f: &EndpointFailure) -> &'static str {
    match f {
        EndpointFailure::Timeout { .. } => "timeout",
        EndpointFailure::Status { .. } => "http_error",
        EndpointFailure::Connection { .. } => "connection",
        EndpointFailure::BadAnswer { .. } => "bad_answer",
    }
}

#[cfg(test)]
#[path = "endpoint_tests.rs"]
mod tests;
