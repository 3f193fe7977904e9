//! Running a study: decoding the frames once, the shared vocabulary, every row, and the
//! result's settings, counts and timings.

use std::sync::Arc;
use std::time::Instant;

use super::frame_cache::{load_frames, Frames};
use super::row_stages::{ApceMemo, RowCarry, RowInputs};
use super::sources::VocabularySource;
use super::Study;
use crate::dataset::FrameRef;
use crate::error::Result;
use crate::eval::result::*;
use crate::frame::ThermalFrame;
use crate::preprocess::{PreprocessSpec, ShinReference};
use crate::progress::{Progress, Stage, StageCounter};
use crate::vocabulary::Vocabulary;

impl Study {
    pub(super) fn run_inner(&self, progress: &dyn Progress) -> Result<StudyResult> {
        let start = Instant::now();
        let db_refs: Vec<FrameRef> = self
            .database
            .iter()
            .flat_map(|s| s.frames.iter().cloned())
            .collect();
        let db_sequence_of: Vec<&str> = self
            .database
            .iter()
            .flat_map(|s| std::iter::repeat_n(s.name.as_str(), s.len()))
            .collect();

        let mut budget = self.memory_budget;
        let t = Instant::now();
        let counter = StageCounter::start(
            progress,
            None,
            Stage::LoadFrames,
            (db_refs.len() + self.query.len()) as u64,
        );
        let db_frames = load_frames(&db_refs, &mut budget, &counter)?;
        let query_frames = load_frames(&self.query.frames, &mut budget, &counter)?;
        let load_frames_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let shared_vocabulary = match &self.vocabulary {
            VocabularySource::File(p) => Some((
                Arc::new(Vocabulary::load_any(p)?),
                VocabularyOrigin::File,
                Some(p.clone()),
            )),
            VocabularySource::Given(v) => Some((v.clone(), VocabularyOrigin::Given, None)),
            VocabularySource::Train(_) => None,
        };
        let vocabulary_s = t.elapsed().as_secs_f64();

        // Shin's database statistics need the database frames themselves.
        let needs_db_frames = self
            .rows
            .iter()
            .any(|r| matches!(r.spec, PreprocessSpec::Shin(ShinReference::Database)));
        let db_for_reference: Vec<ThermalFrame> = match (&db_frames, needs_db_frames) {
            (Frames::OnDisk(refs), true) => {
                refs.iter().map(FrameRef::load).collect::<Result<_>>()?
            }
            _ => Vec::new(),
        };
        let reference: Vec<&ThermalFrame> = match &db_frames {
            Frames::InMemory(v) => v.iter().collect(),
            Frames::OnDisk(_) => db_for_reference.iter().collect(),
        };

        let inputs = RowInputs {
            db_frames: &db_frames,
            query_frames: &query_frames,
            db_refs: &db_refs,
            reference: &reference,
            shared: shared_vocabulary.as_ref(),
        };
        let mut carry = RowCarry {
            training_pool: None,
            budget,
            apce_memo: ApceMemo::new(),
        };
        let mut rows = Vec::with_capacity(self.rows.len());
        for row in &self.rows {
            rows.push(self.run_row(row, &inputs, &mut carry, progress)?);
        }

        let info = |f: &FrameRef, seq: &str| FrameInfo {
            sequence: seq.to_string(),
            timestamp_ns: f.timestamp_ns,
            x: f.pose.x,
            y: f.pose.y,
        };
        let radii = self.ground_truth.radii().to_vec();
        Ok(StudyResult {
            settings: StudySettings {
                dataset: self.dataset_root.clone(),
                query: self.query.name.clone(),
                database: self.database.iter().map(|d| d.name.clone()).collect(),
                sthereo_valley: self.sthereo_valley,
                sample_m: self.sample_m,
                sampling_rule: format!("{:?}", self.sampling_rule),
                radii_m: radii.clone(),
                top_n: self.top_n.clone(),
                extractor: self.extractor.description.clone(),
                vocabulary: self.describe_vocabulary(),
                training: match &self.vocabulary {
                    VocabularySource::Train(t) => Some(TrainingSummary {
                        sequences: t.sequences.iter().map(|s| s.name.clone()).collect(),
                        sample_m: t.sample_m,
                        max_frames: t.max_frames,
                        frames: self.training_frames.len(),
                        params: t.params.clone(),
                        cache_dir: t.cache_dir.clone(),
                    }),
                    _ => None,
                },
                threads: rayon::current_num_threads(),
            },
            counts: StudyCounts {
                queries: self.query.len(),
                database: db_refs.len(),
                queries_without_positives: radii
                    .iter()
                    .map(|&r| {
                        self.query.len()
                            - self
                                .ground_truth
                                .queries_with_positives(r)
                                .expect("radius of the ground truth")
                    })
                    .collect(),
                query_frames_before_sampling: self.query_frames_before_sampling,
                database_frames_before_sampling: self.database_frames_before_sampling,
            },
            timings: StudyTimings {
                load_frames_s,
                vocabulary_s,
                total_s: start.elapsed().as_secs_f64(),
            },
            rows,
            queries: self
                .query
                .frames
                .iter()
                .zip(&self.query_sequence_of)
                .map(|(f, s)| info(f, s))
                .collect(),
            database: db_refs
                .iter()
                .zip(&db_sequence_of)
                .map(|(f, s)| info(f, s))
                .collect(),
        })
    }

    fn describe_vocabulary(&self) -> String {
        match &self.vocabulary {
            VocabularySource::File(p) => format!("file {}", p.display()),
            VocabularySource::Given(v) => format!(
                "given (k = {}, L = {}, {} words)",
                v.k(),
                v.depth(),
                v.word_count()
            ),
            VocabularySource::Train(t) => format!(
                "trained per row on {} frames of {} (one per {} m{}) preprocessed with the row's \
                 database-side preprocessor; k = {}, L = {}, {:?} weighting, {:?} scoring, seed {}",
                self.training_frames.len(),
                t.sequences
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" + "),
                t.sample_m,
                t.max_frames
                    .map(|m| format!(", at most {m}"))
                    .unwrap_or_default(),
                t.params.k,
                t.params.depth,
                t.params.weighting,
                t.params.scoring,
                t.params.seed
            ),
        }
    }
}
