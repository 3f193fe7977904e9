//! One row of a study, stage by stage ([`Study::run_row`]): the row's preprocessors, its
//! vocabulary, its [`Pipeline`], the database and query frames described, the database
//! indexed and queried, recall and precision–recall measured, APCE, and the report's
//! pictures.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::frame_cache::{load_frames, Frames};
use super::sources::VocabularySource;
use super::Study;
use crate::bow::BowVector;
use crate::database::{Database, DirectIndex};
use crate::dataset::FrameRef;
use crate::error::Result;
use crate::eval::apce::{apce, Apce};
use crate::eval::paper::paper_figures_for;
use crate::eval::pictures::{
    spread_indices, RetrievalExample, RowPictures, TranslationExample, RETRIEVAL_EXAMPLES,
    TRANSLATION_EXAMPLES,
};
use crate::eval::result::*;
use crate::eval::row::StudyRow;
use crate::eval::vocab_cache;
use crate::features::Descriptor;
use crate::frame::{GrayImage, ThermalFrame};
use crate::pipeline::{FrameSource, Pipeline};
use crate::preprocess::{PreprocessSpec, Preprocessor, PreprocessorPair, Rescale, Role};
use crate::progress::{Progress, Stage, StageCounter};
use crate::vocabulary::Vocabulary;

/// APCE of the translator rows run so far, by model and style.
pub(super) type ApceMemo = std::collections::HashMap<String, Apce>;

/// A vocabulary shared by every row: the vocabulary, where it came from, its file.
pub(super) type SharedVocabulary = (Arc<Vocabulary>, VocabularyOrigin, Option<PathBuf>);

/// What the feature pass keeps of one frame.
struct FrameOutput {
    bow: BowVector,
    features: usize,
    preprocess: Duration,
    extract: Duration,
    /// (min-max original, translation) for APCE.
    apce_pair: Option<(GrayImage, GrayImage)>,
}

/// The frames a row works on, and what it shares with the other rows.
pub(super) struct RowInputs<'s, 'a> {
    pub db_frames: &'s Frames<'a>,
    pub query_frames: &'s Frames<'a>,
    pub db_refs: &'s [FrameRef],
    /// The frames `shin` takes its database statistics from.
    pub reference: &'s [&'s ThermalFrame],
    pub shared: Option<&'s SharedVocabulary>,
}

/// What rows carry from one to the next: the decoded training frames, the memory budget
/// left, and the APCE of translator rows already run.
pub(super) struct RowCarry<'a> {
    pub training_pool: Option<Frames<'a>>,
    pub budget: u64,
    pub apce_memo: ApceMemo,
}

impl Study {
    /// Runs one row: each stage below in turn, timed.
    pub(super) fn run_row<'a>(
        &'a self,
        row: &'a StudyRow,
        inputs: &RowInputs<'_, '_>,
        carry: &mut RowCarry<'a>,
        progress: &dyn Progress,
    ) -> Result<RowResult> {
        let row_start = Instant::now();
        let mut timings = RowTimings::default();
        let label = Some(row.label.as_str());

        let t = Instant::now();
        let pair = row.spec.build(inputs.reference, &self.translator)?;
        timings.setup_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let (vocabulary, vocabulary_info) =
            self.row_vocabulary(row, &pair, inputs, carry, progress)?;
        timings.vocabulary_s = t.elapsed().as_secs_f64();
        let pipeline =
            Pipeline::new(pair, self.extractor.extractor.clone()).with_vocabulary(vocabulary);

        // The query side of a translator row depends on its model and style only (both modes
        // translate the queries alike), so rows sharing them share their APCE.
        let apce_key = match &row.spec {
            PreprocessSpec::Translator { model, style, .. } if self.apce => {
                Some(format!("{model:?} {style:?}"))
            }
            _ => None,
        };
        let memo_apce = apce_key
            .as_ref()
            .and_then(|k| carry.apce_memo.get(k).cloned());
        let keep_apce = apce_key.is_some() && memo_apce.is_none();

        let t = Instant::now();
        let db_out = describe_frames(
            &pipeline,
            inputs.db_frames,
            Role::Database,
            false,
            label,
            progress,
        )?;
        let mut q_out = describe_frames(
            &pipeline,
            inputs.query_frames,
            Role::Query,
            keep_apce,
            label,
            progress,
        )?;
        timings.features_s = t.elapsed().as_secs_f64();
        for o in db_out.iter().chain(&q_out) {
            timings.preprocess_thread_s += o.preprocess.as_secs_f64();
            timings.extract_thread_s += o.extract.as_secs_f64();
        }
        let db_features: Vec<usize> = db_out.iter().map(|o| o.features).collect();

        let t = Instant::now();
        let vocabulary = pipeline.vocabulary().expect("given above");
        let db = index(vocabulary, db_out)?;
        timings.index_s = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let results = self.query_all(&db, &q_out, label, progress)?;
        let higher = vocabulary.scoring().higher_is_better();
        let radii = self.measure(&results, higher);
        timings.query_s = t.elapsed().as_secs_f64();

        let apce_result = if keep_apce {
            let t = Instant::now();
            let a = row_apce(&mut q_out, label, progress)?;
            timings.apce_s = t.elapsed().as_secs_f64();
            if let Some(k) = apce_key {
                carry.apce_memo.insert(k, a.clone());
            }
            Some(a)
        } else {
            memo_apce
        };

        let pictures = if self.pictures {
            let is_translator = matches!(row.spec, PreprocessSpec::Translator { .. });
            Some(self.row_pictures(pipeline.preprocessors(), is_translator, inputs, &results)?)
        } else {
            None
        };

        let features = feature_counts(&q_out, &db_features, &results);
        timings.total_s = row_start.elapsed().as_secs_f64();
        let pair = pipeline.preprocessors();
        Ok(RowResult {
            label: row.label.clone(),
            spec: row.spec_text.clone(),
            query_preprocessor: pair.query.name(),
            database_preprocessor: pair.database.name(),
            radii,
            apce: apce_result,
            paper: if self.sthereo_valley {
                paper_figures_for(row)
            } else {
                None
            },
            vocabulary: vocabulary_info,
            features,
            timings,
            higher_is_better: higher,
            retrievals: results,
            pictures,
        })
    }

    /// The vocabulary of a row: the shared one, a cached one or one trained now on the
    /// training frames described with the row's database-side preprocessor.
    fn row_vocabulary<'a>(
        &'a self,
        row: &'a StudyRow,
        pair: &PreprocessorPair,
        inputs: &RowInputs<'_, '_>,
        carry: &mut RowCarry<'a>,
        progress: &dyn Progress,
    ) -> Result<(Arc<Vocabulary>, VocabularyInfo)> {
        let info = |v: &Vocabulary, origin, path, frames, descriptors| VocabularyInfo {
            origin,
            path,
            k: v.k(),
            depth: v.depth(),
            words: v.word_count(),
            fingerprint: format!("{:016x}", v.fingerprint()),
            training_frames: frames,
            training_descriptors: descriptors,
        };
        if let Some((v, origin, path)) = inputs.shared {
            return Ok((v.clone(), info(v, *origin, path.clone(), None, None)));
        }
        let VocabularySource::Train(t) = &self.vocabulary else {
            unreachable!("a study without a shared vocabulary trains one");
        };
        let n_train = self.training_frames.len();
        let key = match &t.cache_dir {
            Some(_) => Some(vocab_cache::cache_key(
                &row.spec,
                inputs.db_refs,
                &self.extractor.description,
                &t.params,
                &self.training_frames,
            )?),
            None => None,
        };
        if let (Some(dir), Some(key)) = (&t.cache_dir, &key) {
            if let Some((v, path)) = vocab_cache::lookup(dir, &row.file_stem(), key) {
                let i = info(
                    &v,
                    VocabularyOrigin::Cached,
                    Some(path),
                    Some(n_train),
                    None,
                );
                return Ok((Arc::new(v), i));
            }
        }
        if carry.training_pool.is_none() {
            let counter = StageCounter::start(
                progress,
                Some(&row.label),
                Stage::LoadFrames,
                n_train as u64,
            );
            carry.training_pool = Some(load_frames(
                &self.training_frames,
                &mut carry.budget,
                &counter,
            )?);
        }
        let pool = carry.training_pool.as_ref().expect("just loaded");
        let counter = StageCounter::start(
            progress,
            Some(&row.label),
            Stage::TrainingFeatures,
            n_train as u64,
        );
        // The database side: for the asymmetric translator, min-max (the appearance the
        // database keeps).
        let describer = Pipeline::new(
            PreprocessorPair::same(pair.database.clone()),
            self.extractor.extractor.clone(),
        );
        let descriptors: Vec<Vec<Descriptor>> =
            describer.describe_all(pool, Role::Database, false, |_, _, d| {
                counter.add(1);
                Ok(d.features.descriptors)
            })?;
        let n_desc: usize = descriptors.iter().map(Vec::len).sum();
        let label = row.label.as_str();
        let sink = |e: &crate::progress::ProgressEvent<'_>| {
            progress.report(&crate::progress::ProgressEvent {
                task: Some(label),
                ..*e
            })
        };
        let v = Vocabulary::train(&descriptors, &t.params, &sink)?;
        let path = match (&t.cache_dir, &key) {
            (Some(dir), Some(key)) => Some(vocab_cache::store(dir, &row.file_stem(), key, &v)?),
            _ => None,
        };
        let i = info(
            &v,
            VocabularyOrigin::Trained,
            path,
            Some(n_train),
            Some(n_desc),
        );
        Ok((Arc::new(v), i))
    }

    /// The best `max(top_n)` database entries of every query, in parallel.
    fn query_all(
        &self,
        db: &Database,
        q_out: &[FrameOutput],
        label: Option<&str>,
        progress: &dyn Progress,
    ) -> Result<Vec<Vec<Retrieval>>> {
        let max_n = *self.top_n.last().expect("top_n is not empty");
        let counter = StageCounter::start(progress, label, Stage::Query, q_out.len() as u64);
        q_out
            .par_iter()
            .map(|o| {
                let r = db.query(&o.bow, max_n, None)?;
                counter.add(1);
                Ok(r.iter()
                    .map(|m| Retrieval {
                        database_index: m.entry as usize,
                        score: m.score,
                    })
                    .collect())
            })
            .collect()
    }

    /// Recall@N and the PR curve over the top-1 scores at every radius.
    fn measure(&self, results: &[Vec<Retrieval>], higher: bool) -> Vec<RadiusResult> {
        self.ground_truth
            .radii()
            .iter()
            .enumerate()
            .map(|(ri, &radius)| {
                let positives: Vec<Vec<usize>> = (0..results.len())
                    .map(|q| {
                        self.ground_truth
                            .positives_at(ri, q)
                            .expect("query and radius in range")
                            .to_vec()
                    })
                    .collect();
                RadiusResult::measure(radius, results, &positives, &self.top_n, higher)
            })
            .collect()
    }

    /// The images of a row's sheets (see [`pictures`](crate::eval::pictures)).
    fn row_pictures(
        &self,
        pair: &PreprocessorPair,
        is_translator: bool,
        inputs: &RowInputs<'_, '_>,
        results: &[Vec<Retrieval>],
    ) -> Result<RowPictures> {
        let (db_frames, query_frames, db_refs) =
            (inputs.db_frames, inputs.query_frames, inputs.db_refs);
        let radius_m = self.ground_truth.radii()[0];
        let distance = |q: usize, d: usize| {
            let (a, b) = (&self.query.frames[q].pose, &db_refs[d].pose);
            (a.x - b.x).hypot(a.y - b.y)
        };
        let nearest = |q: usize| {
            (0..db_refs.len())
                .min_by(|&a, &b| distance(q, a).total_cmp(&distance(q, b)))
                .expect("a study has database frames")
        };
        let db_image =
            |d: usize| -> Result<GrayImage> { pair.database.apply(&*db_frames.frame(d)?) };
        let retrievals = spread_indices(results.len(), RETRIEVAL_EXAMPLES)
            .into_par_iter()
            .map(|q| {
                let query_image = pair.query.apply(&*query_frames.frame(q)?)?;
                let top1 = match results[q].first() {
                    Some(m) => Some((
                        m.database_index,
                        distance(q, m.database_index),
                        db_image(m.database_index)?,
                    )),
                    None => None,
                };
                let n = nearest(q);
                let correct = results[q].first().is_some_and(|m| {
                    self.ground_truth
                        .positives_at(0, q)
                        .is_some_and(|p| p.binary_search(&m.database_index).is_ok())
                });
                Ok(RetrievalExample {
                    query: q,
                    query_image,
                    top1,
                    nearest: (n, distance(q, n), db_image(n)?),
                    correct,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let translations = if is_translator {
            spread_indices(results.len(), TRANSLATION_EXAMPLES)
                .into_par_iter()
                .map(|q| {
                    let frame = query_frames.frame(q)?;
                    let translated = pair.query.apply(&frame)?;
                    let rows = translated.height();
                    let n = nearest(q);
                    let day = db_frames.frame(n)?;
                    Ok(TranslationExample {
                        query: q,
                        night: Rescale::MinMax.apply(&frame.top_rows(rows))?,
                        translated,
                        day: Rescale::MinMax.apply(&day.top_rows(rows))?,
                        day_distance_m: distance(q, n),
                    })
                })
                .collect::<Result<Vec<_>>>()?
        } else {
            Vec::new()
        };
        Ok(RowPictures {
            radius_m,
            retrievals,
            translations,
        })
    }
}

/// Every frame of `frames` through the pipeline on the `role` side, keeping the vector, the
/// feature count and stage times, and with `keep_apce` the (min-max original, translation)
/// pair.
fn describe_frames(
    pipeline: &Pipeline,
    frames: &Frames<'_>,
    role: Role,
    keep_apce: bool,
    label: Option<&str>,
    progress: &dyn Progress,
) -> Result<Vec<FrameOutput>> {
    let stage = match role {
        Role::Database => Stage::DatabaseFeatures,
        Role::Query => Stage::QueryFeatures,
    };
    let counter = StageCounter::start(progress, label, stage, frames.len() as u64);
    pipeline.describe_all(frames, role, keep_apce, |_, frame, d| {
        let apce_pair = match d.image {
            Some(image) => {
                // A model with a top crop translates the top rows only: the original is the
                // same rows, min-max normalised on their own as the model saw them.
                let original = if image.height() < frame.height() {
                    Rescale::MinMax.apply(&frame.top_rows(image.height()))?
                } else {
                    Rescale::MinMax.apply(frame)?
                };
                Some((original, image))
            }
            None => None,
        };
        counter.add(1);
        Ok(FrameOutput {
            bow: d.bow.expect("the row's pipeline has a vocabulary"),
            features: d.features.len(),
            preprocess: d.times.preprocess,
            extract: d.times.extract,
            apce_pair,
        })
    })
}

/// The row's database: entry `i` is database frame `i`.
fn index(vocabulary: &Vocabulary, db_out: Vec<FrameOutput>) -> Result<Database> {
    let mut db = Database::for_vocabulary(vocabulary, DirectIndex::None)?;
    for o in db_out {
        db.add(o.bow, None)?;
    }
    Ok(db)
}

/// APCE over the (original, translation) pairs the query pass kept.
fn row_apce(
    q_out: &mut [FrameOutput],
    label: Option<&str>,
    progress: &dyn Progress,
) -> Result<Apce> {
    let pairs: Vec<(GrayImage, GrayImage)> = q_out
        .iter_mut()
        .filter_map(|o| o.apce_pair.take())
        .collect();
    let counter = StageCounter::start(progress, label, Stage::Apce, pairs.len() as u64);
    let a = apce(&pairs)?;
    counter.add(pairs.len() as u64);
    Ok(a)
}

/// Mean feature counts and the frames without features or results.
fn feature_counts(
    q_out: &[FrameOutput],
    db_features: &[usize],
    results: &[Vec<Retrieval>],
) -> FeatureCounts {
    let mean = |v: &mut dyn Iterator<Item = usize>, n: usize| {
        if n == 0 {
            0.0
        } else {
            v.sum::<usize>() as f64 / n as f64
        }
    };
    FeatureCounts {
        mean_query: mean(&mut q_out.iter().map(|o| o.features), q_out.len()),
        mean_database: mean(&mut db_features.iter().copied(), db_features.len()),
        queries_without_features: q_out.iter().filter(|o| o.features == 0).count(),
        database_without_features: db_features.iter().filter(|&&n| n == 0).count(),
        queries_without_results: results.iter().filter(|r| r.is_empty()).count(),
    }
}
