//! `trihelper bench ipc`: hand-off latency of one [`Observation`] between two processes over
//! iceoryx2 zero-copy shared memory, against a Unix-domain-socket copy of the same bytes, in the
//! same run. Ping-pong: the next message goes out once the previous one was acknowledged.
//!
//! Phases are ended by explicit messages, never by a timeout: the sender ends the iceoryx2 phase
//! with a [`DONE_SEQ`] observation, which the peer acknowledges before it connects the socket
//! (see `docs/reliability.md` for the lost hand-off this replaced: the peer used to leave the
//! iceoryx2 phase whenever 5 ms passed without an observation, which a loaded host easily
//! causes).

use super::domain::{config_for, create_node, remove_leftovers, unique_prefix};
use super::error::{ice, IpcError, IpcResult};
use super::topic::{Qos, Receiver, Sender};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use th_types::clock::now_ns;
use th_types::stats::quantile;
use th_types::Observation;

const OBS: &str = "bench/obs";
const ACK: &str = "bench/ack";
const READY_SEQ: u64 = u64::MAX;
/// Sequence number of the observation that ends the iceoryx2 phase.
pub const DONE_SEQ: u64 = u64::MAX - 1;

/// The receiver's acknowledgement: which message, and when it was in hand (CLOCK_MONOTONIC).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::ipc::BenchAck.v1")]
pub struct BenchAck {
    pub seq: u64,
    pub t_recv_ns: u64,
}

/// Options of the benchmark.
#[derive(Debug, Clone)]
pub struct BenchIpcOptions {
    /// The `trihelper` binary, started as the peer (`trihelper bench ipc --peer ...`).
    pub exe: PathBuf,
    pub messages: usize,
    pub warmup: usize,
    /// How long either side waits for the other's next message before giving up.
    pub timeout: Duration,
}

/// Result; all latencies one-way, microseconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchIpcResult {
    pub bytes: usize,
    pub messages: usize,
    pub median_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    pub socket_median_us: f64,
    pub socket_p99_us: f64,
    pub socket_max_us: f64,
    /// socket p99 / iceoryx2 p99.
    pub p99_ratio: f64,
    /// The measured one-way latencies, sorted (for pooling runs; not serialized).
    #[serde(skip)]
    pub ice_samples_us: Vec<f64>,
    #[serde(skip)]
    pub socket_samples_us: Vec<f64>,
}

/// Runs the benchmark (this process is the sender).
pub fn bench_ipc(opts: &BenchIpcOptions) -> IpcResult<BenchIpcResult> {
    let prefix = unique_prefix();
    let sock = std::env::temp_dir().join(format!("{prefix}bench.sock"));
    let r = bench_inner(opts, &prefix, &sock);
    let _ = std::fs::remove_file(&sock);
    remove_leftovers(&prefix);
    r
}

fn bench_inner(opts: &BenchIpcOptions, prefix: &str, sock: &Path) -> IpcResult<BenchIpcResult> {
    let os = |what: &str| {
        let what = what.to_string();
        move |e| IpcError::Os { what, source: e }
    };
    let listener = UnixListener::bind(sock).map_err(os("bind bench socket"))?;
    let config = config_for(prefix)?;
    let node = create_node(&config, "bench_sender")?;
    let obs_tx: Sender<Observation> = Sender::create(&node, OBS, Qos::stream(1))?;
    let mut ack_rx: Receiver<BenchAck> = Receiver::create(&node, ACK, Qos::stream(1))?;
    let mut peer = super::super::supervisor::child::StageChild::spawn(
        th_types::StageId::Perception,
        super::super::supervisor::child::ChildSpec {
            exe: opts.exe.clone(),
            args: vec![
                "bench".into(),
                "ipc".into(),
                "--peer".into(),
                "--prefix".into(),
                prefix.into(),
                "--socket".into(),
                sock.display().to_string(),
                "--timeout-ms".into(),
                opts.timeout.as_millis().to_string(),
            ],
        },
    )?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ice("create waitset"))?;
    let ack_rx_listener = ack_rx.listener();
    let _g = waitset
        .attach_notification(&*ack_rx_listener)
        .map_err(ice("attach"))?;
    let mut wait_ack = |ack_rx: &mut Receiver<BenchAck>, seq: u64| -> IpcResult<BenchAck> {
        let t0 = Instant::now();
        loop {
            ack_rx.drain_events()?;
            ack_rx.refresh()?;
            if let Some(a) = ack_rx.latest().filter(|a| a.seq == seq) {
                return Ok(*a);
            }
            if t0.elapsed() > opts.timeout || peer.reap().is_some() {
                return Err(IpcError::Timeout {
                    what: format!("the bench peer's ack {seq}"),
                    waited_ms: t0.elapsed().as_millis() as u64,
                });
            }
            let _ = waitset.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(50),
            );
        }
    };
    wait_ack(&mut ack_rx, READY_SEQ)?;
    obs_tx.update_connections()?;
    let total = opts.messages + opts.warmup;
    let mut ice_us = Vec::with_capacity(opts.messages);
    for i in 0..total {
        let mut loan = obs_tx.loan()?;
        let o = loan.payload_mut();
        o.episode = i as u64;
        o.camera.width = 640;
        o.camera.height = 480;
        let t_send = now_ns();
        o.t_capture_ns = t_send;
        loan.send()?;
        let a = wait_ack(&mut ack_rx, i as u64)?;
        if i >= opts.warmup {
            ice_us.push(a.t_recv_ns.saturating_sub(t_send) as f64 / 1e3);
        }
    }
    // End of the iceoryx2 phase: the peer acknowledges DONE_SEQ, then connects the socket.
    let mut loan = obs_tx.loan()?;
    loan.payload_mut().episode = DONE_SEQ;
    loan.send()?;
    wait_ack(&mut ack_rx, DONE_SEQ)?;
    // Socket phase: the same number of bytes, copied through the kernel.
    let bytes = std::mem::size_of::<Observation>();
    let (mut stream, _) = listener.accept().map_err(os("accept bench peer"))?;
    let mut buf = vec![0u8; bytes];
    let mut ack = [0u8; 16];
    let mut sock_us = Vec::with_capacity(opts.messages);
    for i in 0..total {
        buf[..8].copy_from_slice(&(i as u64).to_le_bytes());
        let t_send = now_ns();
        buf[8..16].copy_from_slice(&t_send.to_le_bytes());
        stream.write_all(&buf).map_err(os("socket write"))?;
        stream.read_exact(&mut ack).map_err(os("socket read"))?;
        let mut t = [0u8; 8];
        t.copy_from_slice(&ack[8..16]);
        if i >= opts.warmup {
            sock_us.push(u64::from_le_bytes(t).saturating_sub(t_send) as f64 / 1e3);
        }
    }
    drop(stream);
    peer.wait_exit(Duration::from_secs(5));
    ice_us.sort_by(f64::total_cmp);
    sock_us.sort_by(f64::total_cmp);
    let q = |v: &[f64], p: f64| quantile(v, p).unwrap_or(0.0);
    let p99 = q(&ice_us, 0.99);
    let sp99 = q(&sock_us, 0.99);
    Ok(BenchIpcResult {
        bytes,
        messages: opts.messages,
        median_us: q(&ice_us, 0.5),
        p99_us: p99,
        max_us: q(&ice_us, 1.0),
        socket_median_us: q(&sock_us, 0.5),
        socket_p99_us: sp99,
        socket_max_us: q(&sock_us, 1.0),
        p99_ratio: if p99 > 0.0 { sp99 / p99 } else { 0.0 },
        ice_samples_us: ice_us,
        socket_samples_us: sock_us,
    })
}

/// The peer side: acknowledges every observation until [`DONE_SEQ`], then every socket message,
/// then exits. `timeout` bounds every wait for the sender.
pub fn bench_ipc_peer(prefix: &str, sock: &Path, timeout: Duration) -> IpcResult<()> {
    let os = |what: &str| {
        let what = what.to_string();
        move |e| IpcError::Os { what, source: e }
    };
    let config = config_for(prefix)?;
    let node = create_node(&config, "bench_peer")?;
    let mut obs_rx: Receiver<Observation> = Receiver::create(&node, OBS, Qos::stream(1))?;
    let ack_tx: Sender<BenchAck> = Sender::create(&node, ACK, Qos::stream(1))?;
    let t0 = Instant::now();
    while !ack_tx.has_consumers(1) {
        if t0.elapsed() > timeout {
            return Err(IpcError::Timeout {
                what: "the bench sender".into(),
                waited_ms: t0.elapsed().as_millis() as u64,
            });
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    ack_tx.update_connections()?;
    ack_tx.send_copy(BenchAck {
        seq: READY_SEQ,
        t_recv_ns: 0,
    })?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ice("create waitset"))?;
    let obs_rx_listener = obs_rx.listener();
    let _g = waitset
        .attach_notification(&*obs_rx_listener)
        .map_err(ice("attach"))?;
    let mut last_msg = Instant::now();
    loop {
        let _ = waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(50));
        obs_rx.drain_events()?;
        if obs_rx.refresh()? {
            let t = now_ns();
            let seq = obs_rx.latest().map_or(0, |o| o.episode);
            ack_tx.send_copy(BenchAck { seq, t_recv_ns: t })?;
            last_msg = Instant::now();
            if seq == DONE_SEQ {
                break;
            }
        } else if last_msg.elapsed() > timeout {
            return Err(IpcError::Timeout {
                what: "the bench sender's next observation".into(),
                waited_ms: last_msg.elapsed().as_millis() as u64,
            });
        }
    }
    let mut stream = UnixStream::connect(sock).map_err(os("connect bench socket"))?;
    stream
        .set_read_timeout(Some(timeout))
        .map_err(os("set socket timeout"))?;
    let mut buf = vec![0u8; std::mem::size_of::<Observation>()];
    loop {
        match stream.read_exact(&mut buf) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(os("socket read")(e)),
        }
        let t = now_ns();
        let mut ack = [0u8; 16];
        ack[..8].copy_from_slice(&buf[..8]);
        ack[8..].copy_from_slice(&t.to_le_bytes());
        stream.write_all(&ack).map_err(os("socket write"))?;
    }
}
