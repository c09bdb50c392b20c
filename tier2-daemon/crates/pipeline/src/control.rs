//! Requests from outside the data: today the N-pose re-take. Every source — the stdin line
//! `npose`, SIGUSR1, the live view's `npose` service, any later one — queues the same
//! [`Request`] through a [`Controls`] handle; the thread that feeds the pipeline serves the
//! queue between chunks ([`ControlQueue::serve`]), and the recording marks which source asked.
//!
//! Bounded: at most [`CONTROL_QUEUE`] requests wait; one more is answered at once with a
//! refusal. Requests waiting together are one re-take (the wearer stood still once), each
//! answered with its result; it is forced (taken even when the pose is no N-pose) when any of
//! them asks so.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;

use crate::pipeline::Pipeline;
use crate::sink::Sink;

/// Requests that may wait to be served.
pub const CONTROL_QUEUE: usize = 64;

/// Who asked for a re-take, as `/body/calibration` records it.
pub mod source {
    /// The line `npose` on standard input.
    pub const STDIN: &str = "stdin";
    /// The signal SIGUSR1 (`systemctl kill -s USR1 tier2`).
    pub const SIGNAL: &str = "SIGUSR1";
    /// A call of the live view's `npose` service.
    pub const LIVE_VIEW: &str = "live view";
}

/// How a request is answered: the re-take's report, or why it was refused.
pub type Reply = Box<dyn FnOnce(Result<String, String>) + Send>;

/// One request: re-take the N-pose.
pub struct Request {
    /// Who asked ([`source`]).
    pub source: &'static str,
    /// Take the pose even if it is no N-pose (`npose force`).
    pub force: bool,
    reply: Option<Reply>,
}

impl Request {
    fn answer(self, result: Result<String, String>) {
        if let Some(reply) = self.reply {
            reply(result);
        }
    }
}

/// A handle to queue requests from any thread.
#[derive(Clone)]
pub struct Controls {
    tx: SyncSender<Request>,
    refused: Arc<AtomicU64>,
}

impl Controls {
    /// Ask for an N-pose re-take on behalf of `source` (`force`: even if the pose is no
    /// N-pose); `reply`, if given, gets the outcome (at once, when the queue is full).
    pub fn retake_npose(&self, source: &'static str, force: bool, reply: Option<Reply>) {
        match self.tx.try_send(Request {
            source,
            force,
            reply,
        }) {
            Ok(()) => {}
            Err(TrySendError::Full(r)) | Err(TrySendError::Disconnected(r)) => {
                self.refused.fetch_add(1, Ordering::Relaxed);
                r.answer(Err(format!(
                    "{CONTROL_QUEUE} requests are already waiting: try again in a moment"
                )));
            }
        }
    }
}

/// The queue the pipeline's thread serves.
pub struct ControlQueue {
    rx: Receiver<Request>,
    controls: Controls,
}

impl std::fmt::Debug for ControlQueue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ControlQueue")
    }
}

impl Default for ControlQueue {
    fn default() -> Self {
        ControlQueue::new()
    }
}

impl ControlQueue {
    /// An empty queue.
    pub fn new() -> ControlQueue {
        let (tx, rx) = sync_channel(CONTROL_QUEUE);
        ControlQueue {
            rx,
            controls: Controls {
                tx,
                refused: Arc::default(),
            },
        }
    }

    /// A handle for a source of requests.
    pub fn controls(&self) -> Controls {
        self.controls.clone()
    }

    /// Requests refused because the queue was full.
    pub fn refused(&self) -> u64 {
        self.controls.refused.load(Ordering::Relaxed)
    }

    /// Serve what is waiting: one re-take for all of it (named after the first to ask), each
    /// request answered, the outcome logged. Returns the outcome, if anything was waiting.
    pub fn serve(
        &self,
        pipeline: &mut Pipeline,
        out: &mut dyn Sink,
    ) -> Option<Result<String, String>> {
        let waiting: Vec<Request> = self.rx.try_iter().collect();
        let first = waiting.first()?.source;
        let force = waiting.iter().any(|r| r.force);
        let result = pipeline.retake_npose(first, force, out);
        match &result {
            Ok(done) => tracing::info!(source = first, asked = waiting.len(), force, "{done}"),
            Err(why) => tracing::warn!(source = first, "N-pose not re-taken: {why}"),
        }
        for r in waiting {
            r.answer(result.clone());
        }
        Some(result)
    }
}
