//! Background work: spawn on a thread, report progress, cancel, catch panics, deliver results;
//! and the queue that polls every job of the workbench in one place ([`JobQueue`]).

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

/// What a queued job is, so that a panel can ask whether one of its kind runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// Reading a cloud file or making the demo scene.
    LoadCloud,
    /// Reading a robot model and its meshes.
    LoadModel,
    /// Rendering a replay to a GIF.
    ExportReplay,
    /// Writing results or parameters.
    Save,
    /// Importing RGB-D frames.
    Import,
    /// Encoding a screenshot.
    Screenshot,
}

/// A queued job as the queue sees it: its label, progress and outcome, turned into the
/// command that applies it.
trait Queued<C> {
    fn label(&self) -> &str;
    fn progress(&self) -> f32;
    fn cancel(&self);
    fn poll(&mut self) -> Option<C>;
}

struct Entry<T, C> {
    job: Job<T>,
    finish: Option<Box<dyn FnOnce(JobOutcome<T>) -> C>>,
}

impl<T: Send + 'static, C> Queued<C> for Entry<T, C> {
    fn label(&self) -> &str {
        &self.job.label
    }

    fn progress(&self) -> f32 {
        self.job.progress()
    }

    fn cancel(&self) {
        self.job.cancel();
    }

    fn poll(&mut self) -> Option<C> {
        let outcome = self.job.poll()?;
        self.finish.take().map(|finish| finish(outcome))
    }
}

/// The workbench's background jobs, each with what to do with its outcome: one poller for all
/// of them. `C` is what an outcome becomes (the app's command).
pub struct JobQueue<C> {
    next_id: u64,
    running: Vec<Running<C>>,
}

struct Running<C> {
    id: u64,
    kind: JobKind,
    cancellable: bool,
    job: Box<dyn Queued<C>>,
}

impl<C> Default for JobQueue<C> {
    fn default() -> Self {
        JobQueue {
            next_id: 1,
            running: Vec::new(),
        }
    }
}

/// A queued job as the status bar shows it.
pub struct JobView<'a> {
    /// Identifies it for [`JobQueue::cancel`].
    pub id: u64,
    /// What it is.
    pub kind: JobKind,
    /// What it is doing.
    pub label: &'a str,
    /// Progress 0..1.
    pub progress: f32,
    /// Whether it can be cancelled.
    pub cancellable: bool,
}

impl<C: 'static> JobQueue<C> {
    /// Queues `job`; when it ends, `finish` turns its outcome into a command. Returns its id.
    pub fn push<T: Send + 'static>(
        &mut self,
        kind: JobKind,
        job: Job<T>,
        cancellable: bool,
        finish: impl FnOnce(JobOutcome<T>) -> C + 'static,
    ) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        let entry = Entry {
            job,
            finish: Some(Box::new(finish)),
        };
        self.running.push(Running {
            id,
            kind,
            cancellable,
            job: Box::new(entry),
        });
        id
    }

    /// The commands of the jobs that ended, in the order they were queued; they leave the queue.
    pub fn poll(&mut self) -> Vec<C> {
        let mut done = Vec::new();
        self.running.retain_mut(|r| match r.job.poll() {
            Some(command) => {
                done.push(command);
                false
            }
            None => true,
        });
        done
    }

    /// Asks job `id` to stop (its outcome still arrives, as a failure or a partial result).
    pub fn cancel(&self, id: u64) {
        if let Some(r) = self.running.iter().find(|r| r.id == id) {
            r.job.cancel();
        }
    }

    /// The jobs running, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = JobView<'_>> {
        self.running.iter().map(|r| JobView {
            id: r.id,
            kind: r.kind,
            label: r.job.label(),
            progress: r.job.progress(),
            cancellable: r.cancellable,
        })
    }

    /// Whether a job of `kind` runs.
    pub fn runs(&self, kind: JobKind) -> bool {
        self.running.iter().any(|r| r.kind == kind)
    }

    /// How many jobs of `kind` run.
    pub fn count(&self, kind: JobKind) -> usize {
        self.running.iter().filter(|r| r.kind == kind).count()
    }

    /// Whether nothing runs.
    pub fn is_empty(&self) -> bool {
        self.running.is_empty()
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
    fn the_queue_turns_each_outcome_into_its_command_once() {
        let mut queue: JobQueue<String> = JobQueue::default();
        queue.push(
            JobKind::Save,
            Job::spawn("a", |_| Ok(1), || {}),
            false,
            |o| format!("a {o:?}"),
        );
        let slow = queue.push(
            JobKind::ExportReplay,
            Job::spawn(
                "b",
                |cx| {
                    while !cx.cancelled() {
                        std::thread::yield_now();
                    }
                    Err::<u8, _>("cancelled".to_owned())
                },
                || {},
            ),
            true,
            |o| format!("b {o:?}"),
        );
        assert!(queue.runs(JobKind::ExportReplay));
        let mut done = Vec::new();
        while done.is_empty() {
            done = queue.poll();
        }
        assert_eq!(done, vec!["a Done(1)".to_owned()]);
        assert_eq!(queue.iter().map(|j| j.label).collect::<Vec<_>>(), ["b"]);
        queue.cancel(slow);
        let mut done = Vec::new();
        while done.is_empty() {
            done = queue.poll();
        }
        assert_eq!(done, vec![r#"b Failed("cancelled")"#.to_owned()]);
        assert!(queue.is_empty() && queue.poll().is_empty());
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
