//! Reading OpenAI-compatible chat-completions answers.

/// The assistant text of an OpenAI chat-completions response (`choices[0].message.content`).
pub fn chat_content(body: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(body).ok()?;
    let c = v.get("choices")?.get(0)?.get("message")?.get("content")?;
    c.as_str().map(str::to_string)
}

/// Tokens an OpenAI-compatible answer reports (`usage.total_tokens`), 0 when absent.
pub fn usage_tokens(body: &str) -> u64 {
    serde_json::from_str::<serde_json::Value>(body)
        .ok()
        .and_then(|v| v.get("usage")?.get("total_tokens")?.as_u64())
        .unwrap_or(0)
}

#[cfg(test)]
pub(crate) mod test_server {
    //! A one-shot HTTP server on 127.0.0.1 for the endpoint tests.
    use std::io::{Read, Write};
    use std::net::TcpListener;

    /// Serves one request: replies `body` with `status` after `delay_ms`; returns the URL and a
    /// handle yielding the request text.
    pub fn serve_once(status: u16, body: String, delay_ms: u64) -> (String, std::thread::JoinHandle<String>) {
        let l = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1");
        let url = format!("http://{}/v1/chat/completions", l.local_addr().expect("addr"));
        let h = std::thread::spawn(move || {
            let Ok((mut s, _)) = l.accept() else {
                return String::new();
            };
            let req = read_request(&mut s);
            std::thread::sleep(std::time::Duration::from_millis(delay_ms));
            let resp = format!(
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
                body.len()
            );
            let _ = s.write_all(resp.as_bytes());
            req
        });
        (url, h)
    }

    /// Reads one HTTP request (headers and a `Content-Length` body) and returns its text.
    pub fn read_request(s: &mut impl Read) -> String {
        let mut req = Vec::new();
        let mut buf = [0u8; 65536];
        while let Ok(n) = s.read(&mut buf) {
            if n == 0 {
                break;
            }
            req.extend_from_slice(&buf[..n]);
            let text = String::from_utf8_lossy(&req);
            if let Some(p) = text.find("\r\n\r\n") {
                let len = text[..p]
                    .lines()
                    .find_map(|l| {
                        l.to_ascii_lowercase()
                            .strip_prefix("content-length:")
                            .map(|v| v.trim().to_string())
                    })
                    .and_then(|v| v.parse::<usize>().ok())
                    .unwrap_or(0);
                if req.len() >= p + 4 + len {
                    break;
                }
            }
        }
        String::from_utf8_lossy(&req).into_owned()
    }

    /// Endpoint settings for a test server at `url`: no key, no retries, no cache.
    pub fn settings(name: &'static str, url: &str, timeout_ms: u64) -> crate::endpoint::EndpointSettings {
        crate::endpoint::EndpointSettings {
            name,
            url: url.to_string(),
            timeout_ms,
            retries: 0,
            budget_ms: timeout_ms,
            cache: crate::answer_cache::CacheMode::Off,
            ..crate::config::PolicyConfig::default().llm_endpoint()
        }
    }

    /// An OpenAI chat-completions body whose answer is `content`.
    pub fn chat_body(content: &str) -> String {
        serde_json::json!({"choices": [{"message": {"role": "assistant", "content": content}}]}).to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chat_content_parses() {
        assert_eq!(
            chat_content(&test_server::chat_body("0.7")).as_deref(),
            Some("0.7")
        );
        assert_eq!(chat_content("{}"), None);
        assert_eq!(chat_content("not json"), None);
    }
}
