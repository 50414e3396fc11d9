//! `--jobs N`: N workers, each with its own pipeline, run the episodes still to do; their
//! finished episodes come back over a channel to the one thread that writes the results file.

use super::harness::{Bars, EvalError, Sink};
use std::sync::atomic::{AtomicBool, Ordering};
use trihelper_runtime::episode::{EpisodeRunner, RunError};
use trihelper_runtime::record::EpisodeRecord;

enum Msg {
    Done(usize, Box<EpisodeRecord>),
    Failed(usize, String),
}

/// Worker `w`'s share of `todo`: every `jobs`-th episode from the `w`-th, in order.
pub fn deal(todo: &[usize], jobs: usize, w: usize) -> Vec<usize> {
    todo.iter().skip(w).step_by(jobs.max(1)).copied().collect()
}

/// Runs `todo` on `jobs` workers and feeds every finished episode to `sink` on this thread.
/// The first failure (a worker's runner, or the sink) stops the other workers after the
/// episode they are in; the episodes already written stay.
pub fn run_workers(
    make: &(dyn Fn() -> Result<Box<dyn EpisodeRunner>, EvalError> + Sync),
    jobs: usize,
    todo: &[usize],
    sink: &mut Sink<'_>,
    bars: &Bars,
) -> Result<(), RunError> {
    let jobs = jobs.clamp(1, todo.len().max(1));
    let stop = AtomicBool::new(false);
    let (tx, rx) = crossbeam_channel::unbounded::<Msg>();
    let shares: Vec<Vec<usize>> = (0..jobs).map(|w| deal(todo, jobs, w)).collect();
    let lines: Vec<indicatif::ProgressBar> = (0..jobs).map(|_| bars.worker_line()).collect();
    let mut first_err: Option<RunError> = None;
    std::thread::scope(|s| {
        for (w, share) in shares.iter().enumerate() {
            let (tx, stop) = (tx.clone(), &stop);
            s.spawn(move || {
                let mut runner = match make() {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = tx.send(Msg::Failed(w, e.to_string()));
                        return;
                    }
                };
                let mut on_done = |rec: EpisodeRecord| -> Result<(), RunError> {
                    tx.send(Msg::Done(w, Box::new(rec)))
                        .map_err(|_| RunError::Sink("the results writer has stopped".into()))?;
                    if stop.load(Ordering::Relaxed) {
                        return Err(RunError::Sink("stopped by another worker's failure".into()));
                    }
                    Ok(())
                };
                if let Err(e) = runner.run(share, &mut on_done) {
                    if !stop.load(Ordering::Relaxed) {
                        let _ = tx.send(Msg::Failed(w, e.to_string()));
                    }
                }
            });
        }
        drop(tx);
        let mut done = vec![0usize; jobs];
        let show = |w: usize, done: &[usize]| {
            let share = &shares[w];
            match share.get(done[w]) {
                Some(i) => lines[w].set_message(format!(
                    "worker {}: episode {i} ({}/{})",
                    w + 1,
                    done[w] + 1,
                    share.len()
                )),
                None => lines[w].set_message(format!("worker {}: done ({} episodes)", w + 1, share.len())),
            }
        };
        for w in 0..jobs {
            show(w, &done);
        }
        for msg in rx {
            match msg {
                Msg::Done(w, rec) => {
                    done[w] += 1;
                    show(w, &done);
                    if first_err.is_none() {
                        if let Err(e) = sink(*rec) {
                            stop.store(true, Ordering::Relaxed);
                            first_err = Some(e);
                        }
                    }
                }
                Msg::Failed(w, e) => {
                    stop.store(true, Ordering::Relaxed);
                    lines[w].set_message(format!("worker {}: failed", w + 1));
                    first_err.get_or_insert(RunError::Runtime(format!("worker {}: {e}", w + 1)));
                }
            }
        }
    });
    for l in &lines {
        l.finish_and_clear();
    }
    first_err.map_or(Ok(()), Err)
}

#[cfg(test)]
mod tests {
    use super::deal;

    #[test]
    fn deal_is_round_robin_and_covers_everything() {
        let todo: Vec<usize> = (10..20).collect();
        assert_eq!(deal(&todo, 3, 0), vec![10, 13, 16, 19]);
        assert_eq!(deal(&todo, 3, 1), vec![11, 14, 17]);
        assert_eq!(deal(&todo, 3, 2), vec![12, 15, 18]);
        let mut all: Vec<usize> = (0..3).flat_map(|w| deal(&todo, 3, w)).collect();
        all.sort();
        assert_eq!(all, todo);
    }
}
