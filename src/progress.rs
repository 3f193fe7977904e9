//! Progress reports of long jobs (training a vocabulary, describing and indexing frames, a
//! study, generating a synthetic world), so that a front end can draw progress bars without
//! the library knowing about terminals.
//!
//! One trait for every job: a job reports [`ProgressEvent`]s (`done` of `total` units of a
//! [`Stage`], for an optional task such as a study row or a sequence) to a [`Progress`]
//! sink, possibly from several threads at once. Any `Fn(&ProgressEvent) + Sync` closure is a
//! sink; [`NoProgress`] ignores every report. A stage reports `0 / total` when it starts,
//! then at most about a thousand times, the last report having `done == total`.

use std::sync::atomic::{AtomicU64, Ordering};

/// The stage of a job a [`ProgressEvent`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[non_exhaustive]
pub enum Stage {
    /// Decoding frames; `done` counts frames.
    LoadFrames,
    /// Preprocessing and extracting features of frames a vocabulary is trained on; `done`
    /// counts frames.
    TrainingFeatures,
    /// Clustering the vocabulary tree; `done` counts descriptors that reached their leaf.
    Clustering,
    /// Computing the vocabulary's IDF weights; `done` counts training images re-quantised.
    Weighting,
    /// Preprocessing, extracting and transforming database frames; `done` counts frames.
    DatabaseFeatures,
    /// Preprocessing, extracting and transforming query frames; `done` counts frames.
    QueryFeatures,
    /// Querying a database; `done` counts queries.
    Query,
    /// Computing APCE between original queries and their translations; `done` counts image
    /// pairs (reported once, at the end).
    Apce,
    /// Generating a synthetic world's scene (the event's task is the world's sequence
    /// prefix); `done` is 0 or 1.
    WorldScene,
    /// The synthetic world's thermal precomputation (surface temperatures over the simulated
    /// days; the event's task is the sequence prefix); `done` is 0 or 1.
    WorldPrecomputation,
    /// Rendering and writing the frames of one synthetic sequence (the event's task names
    /// it); `done` counts frames.
    WorldFrames,
}

impl Stage {
    /// A short human-readable name ("database features", "query", ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::LoadFrames => "load frames",
            Self::TrainingFeatures => "training features",
            Self::Clustering => "train vocabulary",
            Self::Weighting => "weight vocabulary",
            Self::DatabaseFeatures => "database features",
            Self::QueryFeatures => "query features",
            Self::Query => "query",
            Self::Apce => "APCE",
            Self::WorldScene => "generate the world",
            Self::WorldPrecomputation => "thermal precomputation",
            Self::WorldFrames => "render frames",
        }
    }
}

/// One progress report: `done` of `total` units of `stage` are finished, for `task` (a study
/// row's label, a sequence's name; `None` for a job's shared stages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgressEvent<'a> {
    /// The task the stage belongs to, if any.
    pub task: Option<&'a str>,
    /// The stage.
    pub stage: Stage,
    /// Units finished (monotone within a stage; the last report of a stage has
    /// `done == total`).
    pub done: u64,
    /// Units in the stage.
    pub total: u64,
}

/// Receives [`ProgressEvent`]s, possibly from several threads at once (hence `Sync`).
pub trait Progress: Sync {
    /// Called with the latest progress.
    fn report(&self, event: &ProgressEvent<'_>);
}

impl<F: Fn(&ProgressEvent<'_>) + Sync> Progress for F {
    fn report(&self, event: &ProgressEvent<'_>) {
        self(event)
    }
}

/// A [`Progress`] that ignores every report.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn report(&self, _: &ProgressEvent<'_>) {}
}

/// Counts finished units of one stage from many threads and forwards a report each time
/// another 1/1000 of the total (or the last unit) is done.
pub(crate) struct StageCounter<'a> {
    task: Option<&'a str>,
    stage: Stage,
    total: u64,
    step: u64,
    done: AtomicU64,
    sink: &'a dyn Progress,
}

impl<'a> StageCounter<'a> {
    /// Starts a stage (reports `0 / total`).
    pub(crate) fn start(
        sink: &'a dyn Progress,
        task: Option<&'a str>,
        stage: Stage,
        total: u64,
    ) -> Self {
        sink.report(&ProgressEvent {
            task,
            stage,
            done: 0,
            total,
        });
        Self {
            task,
            stage,
            total,
            step: (total / 1000).max(1),
            done: AtomicU64::new(0),
            sink,
        }
    }

    /// Records `n` more finished units.
    pub(crate) fn add(&self, n: u64) {
        if n == 0 {
            return;
        }
        let before = self.done.fetch_add(n, Ordering::Relaxed);
        let after = before + n;
        if after / self.step != before / self.step || after == self.total {
            self.sink.report(&ProgressEvent {
                task: self.task,
                stage: self.stage,
                done: after.min(self.total),
                total: self.total,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn counter_reports_start_and_end() {
        let seen = Mutex::new(Vec::new());
        let sink = |e: &ProgressEvent<'_>| seen.lock().unwrap().push((e.done, e.total));
        let c = StageCounter::start(&sink, Some("minmax"), Stage::Query, 3);
        c.add(1);
        c.add(0);
        c.add(2);
        assert_eq!(*seen.lock().unwrap(), vec![(0, 3), (1, 3), (3, 3)]);
    }

    #[test]
    fn counter_reports_about_a_thousand_times() {
        let n = std::sync::atomic::AtomicUsize::new(0);
        let sink = |_: &ProgressEvent<'_>| {
            n.fetch_add(1, Ordering::Relaxed);
        };
        let c = StageCounter::start(&sink, None, Stage::Clustering, 1_000_000);
        for _ in 0..1_000_000 {
            c.add(1);
        }
        assert_eq!(n.load(Ordering::Relaxed), 1001);
    }
}
