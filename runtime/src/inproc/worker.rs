//! A stage thread behind a pair of crossbeam channels: the scheduler submits one job at a time
//! and collects its result (blocking, with a timeout, or by polling).

use crossbeam_channel::{bounded, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The result of one job: its sequence number, the compute time in the thread, the output.
struct Done<O> {
    seq: u64,
    ms: f64,
    out: O,
}

/// One stage thread.
pub(crate) struct Worker<I, O> {
    name: &'static str,
    tx: Option<Sender<(u64, I)>>,
    rx: Receiver<Done<O>>,
    seq: u64,
    /// Sequence number and submit time of the job in flight.
    pending: Option<(u64, Instant)>,
    handle: Option<JoinHandle<()>>,
}

/// The stage thread exited (it panicked or its state was dropped).
#[derive(Debug, thiserror::Error)]
#[error("the {0} stage thread is gone (it panicked; see the log above)")]
pub(crate) struct WorkerGone(pub &'static str);

impl<I: Send + 'static, O: Send + 'static> Worker<I, O> {
    /// Starts a thread that owns `state` and runs `f` on each submitted job.
    pub fn spawn<S: Send + 'static>(
        name: &'static str,
        mut state: S,
        mut f: impl FnMut(&mut S, I) -> O + Send + 'static,
    ) -> Result<Worker<I, O>, std::io::Error> {
        let (tx, rx_in) = bounded::<(u64, I)>(1);
        let (tx_out, rx) = bounded::<Done<O>>(1);
        let handle = std::thread::Builder::new()
            .name(format!("th-{name}"))
            .spawn(move || {
                for (seq, inp) in rx_in {
                    let t = Instant::now();
                    let out = {
                        let _s = tracing::debug_span!("stage", name).entered();
                        f(&mut state, inp)
                    };
                    let ms = th_types::clock::ms_since(t);
                    if tx_out.send(Done { seq, ms, out }).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Worker {
            name,
            tx: Some(tx),
            rx,
            seq: 0,
            pending: None,
            handle: Some(handle),
        })
    }

    /// Whether a job is in flight.
    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Milliseconds the job in flight has been running.
    pub fn pending_ms(&self) -> Option<f64> {
        self.pending.map(|(_, t)| th_types::clock::ms_since(t))
    }

    /// Submits a job; the caller must not submit while [`Worker::busy`].
    pub fn submit(&mut self, inp: I) -> Result<(), WorkerGone> {
        debug_assert!(self.pending.is_none(), "submit while busy");
        self.seq += 1;
        let tx = self.tx.as_ref().ok_or(WorkerGone(self.name))?;
        tx.send((self.seq, inp)).map_err(|_| WorkerGone(self.name))?;
        self.pending = Some((self.seq, Instant::now()));
        Ok(())
    }

    /// Waits for the job in flight: (compute ms, output).
    pub fn wait(&mut self) -> Result<(f64, O), WorkerGone> {
        let d = self.rx.recv().map_err(|_| WorkerGone(self.name))?;
        Ok(self.accept(d))
    }

    /// Waits at most `timeout`; `None` when the job is still running.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Result<Option<(f64, O)>, WorkerGone> {
        match self.rx.recv_timeout(timeout) {
            Ok(d) => Ok(Some(self.accept(d))),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Err(WorkerGone(self.name)),
        }
    }

    /// The finished job's result, if it is done.
    pub fn poll(&mut self) -> Result<Option<(f64, O)>, WorkerGone> {
        match self.rx.try_recv() {
            Ok(d) => Ok(Some(self.accept(d))),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => Err(WorkerGone(self.name)),
        }
    }

    /// Submit and wait (lockstep).
    pub fn call(&mut self, inp: I) -> Result<(f64, O), WorkerGone> {
        if self.busy() {
            self.wait()?;
        }
        self.submit(inp)?;
        self.wait()
    }

    fn accept(&mut self, d: Done<O>) -> (f64, O) {
        if self.pending.is_some_and(|(s, _)| s == d.seq) {
            self.pending = None;
        }
        (d.ms, d.out)
    }
}

impl<I, O> Drop for Worker<I, O> {
    fn drop(&mut self) {
        self.tx = None;
        // Unblock a thread waiting to send its last result.
        while self.rx.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            // A job in flight finishes first; its result is dropped with the channel.
            let _ = h.join();
        }
    }
}
