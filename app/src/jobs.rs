//! Background work: spawn on a thread, report progress, cancel, catch panics, deliver results.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

/// What a job sees: its cancel flag and a progress counter.
#[derive(Clone)]
pub struct JobContext {
    cancel: Arc<AtomicBool>,
    /// Progress in millionths (0..=1_000_000).
    progress: Arc<AtomicU64>,
}

impl JobContext {
    /// The cancel flag, for core functions that take one.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }

    /// True once the job has been cancelled.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Reports `done` of `total` units.
    pub fn set_progress(&self, done: usize, total: usize) {
        let fraction = if total == 0 {
            1.0
        } else {
            done as f64 / total as f64
        };
        self.progress
            .store((fraction.clamp(0.0, 1.0) * 1e6) as u64, Ordering::Relaxed);
    }
}

/// How a job ended.
#[derive(Debug)]
pub enum JobOutcome<T> {
    /// It returned a value.
    Done(T),
    /// It returned an error (already phrased for the user).
    Failed(String),
    /// It panicked; the message is the panic's.
    Panicked(String),
}

/// A running job whose result is collected with [`Job::poll`].
pub struct Job<T> {
    /// What it is doing, for the status line.
    pub label: String,
    context: JobContext,
    receiver: Receiver<JobOutcome<T>>,
    started: Instant,
}

impl<T: Send + 'static> Job<T> {
    /// Runs `work` on a new thread; `on_done` is called from that thread when it ends (to wake
    /// the UI).
    pub fn spawn(
        label: impl Into<String>,
        work: impl FnOnce(&JobContext) -> Result<T, String> + Send + 'static,
        on_done: impl FnOnce() + Send + 'static,
    ) -> Self {
        let context = JobContext {
            cancel: Arc::new(AtomicBool::new(false)),
            progress: Arc::new(AtomicU64::new(0)),
        };
        let (sender, receiver) = channel();
        let thread_context = context.clone();
        let label = label.into();
        let spawned = std::thread::Builder::new()
            .name(format!("job: {label}"))
            .spawn(move || {
                let outcome = match catch_unwind(AssertUnwindSafe(|| work(&thread_context))) {
                    Ok(Ok(value)) => JobOutcome::Done(value),
                    Ok(Err(message)) => JobOutcome::Failed(message),
                    Err(payload) => JobOutcome::Panicked(panic_message(payload.as_ref())),
                };
                // The receiver is gone when the job was abandoned; nothing to deliver then.
                let _ = sender.send(outcome);
                on_done();
            });
        if let Err(e) = spawned {
            let (sender, failed) = channel();
            let _ = sender.send(JobOutcome::Failed(format!("could not start a thread: {e}")));
            return Job {
                label,
                context,
                receiver: failed,
                started: Instant::now(),
            };
        }
        Job {
            label,
            context,
            receiver,
            started: Instant::now(),
        }
    }

    /// The outcome, once the job has ended.
    pub fn poll(&self) -> Option<JobOutcome<T>> {
        match self.receiver.try_recv() {
            Ok(outcome) => Some(outcome),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(JobOutcome::Panicked(
                "the job ended without a result".to_owned(),
            )),
        }
    }

    /// Blocks until the job ends (headless rendering and tests).
    pub fn wait(&self) -> JobOutcome<T> {
        self.receiver
            .recv()
            .unwrap_or_else(|_| JobOutcome::Panicked("the job ended without a result".to_owned()))
    }

    /// Asks the job to stop; its result, if any, should then be ignored.
    pub fn cancel(&self) {
        self.context.cancel.store(true, Ordering::Relaxed);
    }

    /// Progress 0..1.
    pub fn progress(&self) -> f32 {
        self.context.progress.load(Ordering::Relaxed) as f32 / 1e6
    }

    /// Seconds since the job started.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_errors_and_panics_are_all_delivered() {
        let done = Job::spawn("ok", |_| Ok(42), || {});
        assert!(matches!(done.wait(), JobOutcome::Done(42)));
        let failed: Job<()> = Job::spawn("err", |_| Err("bad file".to_owned()), || {});
        assert!(matches!(failed.wait(), JobOutcome::Failed(m) if m == "bad file"));
        let panicked: Job<()> = Job::spawn("panic", |_| panic!("index out of bounds"), || {});
        match panicked.wait() {
            JobOutcome::Panicked(m) => assert!(m.contains("index out of bounds"), "{m}"),
            other => panic!("expected a caught panic, got {other:?}"),
        }
    }

    #[test]
    fn cancel_reaches_the_job_and_progress_is_reported() {
        let job: Job<u32> = Job::spawn(
            "spin",
            |cx| {
                cx.set_progress(1, 4);
                while !cx.cancelled() {
                    std::thread::yield_now();
                }
                Err("cancelled".to_owned())
            },
            || {},
        );
        while job.progress() < 0.25 {
            std::thread::yield_now();
        }
        job.cancel();
        assert!(matches!(job.wait(), JobOutcome::Failed(_)));
    }
}
