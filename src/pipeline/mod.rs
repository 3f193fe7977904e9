//! The place-recognition pipeline: thermal frame → preprocessor (of the frame's
//! [`Role`]) → 8-bit image → extractor → features → vocabulary → bag-of-words vector (and,
//! with a direct index, feature vector) → database.
//!
//! A [`Pipeline`] holds the [`PreprocessorPair`], the [`Extractor`] and, once given, the
//! [`Vocabulary`]; it is `Send + Sync` and describes frames from many threads at once. The
//! command line, the evaluation and user code all go through it, so a frame is turned into a
//! vector in one place. [`PipelineSpec`] is its front end as plain values (what the command
//! line takes and a database's manifest records).
//!
//! ```
//! use std::sync::Arc;
//! use thermal_vpr::pipeline::{Pipeline, PipelineSpec};
//! use thermal_vpr::preprocess::{Role, TranslatorOptions};
//! use thermal_vpr::ThermalFrame;
//! # fn main() -> thermal_vpr::Result<()> {
//! let pipeline = PipelineSpec::default().build(&[], &TranslatorOptions::default())?;
//! let frame = ThermalFrame::new(64, 48, 14, (0..64 * 48).map(|i| (i % 97) as u16 * 50).collect())?;
//! let features = pipeline.features(&frame, Role::Database)?;
//! assert_eq!(features.keypoints.len(), features.descriptors.len());
//! # Ok(()) }
//! ```

mod frames;
mod spec;

pub use frames::{FrameSource, ImageFiles};
pub use spec::{ExtractorKind, PipelineSpec, SelectionMode};

use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::bow::{BowVector, FeatureVector};
use crate::database::{Database, DirectIndex, QueryResult};
use crate::error::{Error, Result};
use crate::features::{Extractor, Features};
use crate::frame::{GrayImage, ThermalFrame};
use crate::preprocess::{PreprocessorPair, Role};
use crate::progress::{Progress, Stage, StageCounter};
use crate::vocabulary::Vocabulary;

/// Preprocessors, extractor and vocabulary; see the [module docs](self).
#[derive(Clone)]
pub struct Pipeline {
    preprocessors: PreprocessorPair,
    extractor: Arc<dyn Extractor>,
    vocabulary: Option<Arc<Vocabulary>>,
    direct_index: DirectIndex,
    spec: Option<PipelineSpec>,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("preprocessors", &self.preprocessors)
            .field("extractor", &self.extractor.name())
            .field(
                "vocabulary",
                &self.vocabulary.as_ref().map(|v| v.fingerprint()),
            )
            .field("direct_index", &self.direct_index)
            .field("spec", &self.spec)
            .finish()
    }
}

/// Wall time of each stage of describing one frame (the thread's, not the job's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Preprocessing.
    pub preprocess: Duration,
    /// Feature extraction.
    pub extract: Duration,
    /// Vocabulary transform (zero without a vocabulary).
    pub transform: Duration,
}

/// What the pipeline makes of one frame.
#[derive(Clone, Debug)]
pub struct Description {
    /// The preprocessed image, when asked for (see [`Pipeline::describe`]).
    pub image: Option<GrayImage>,
    /// Keypoints and descriptors.
    pub features: Features,
    /// The bag-of-words vector (with a vocabulary).
    pub bow: Option<BowVector>,
    /// The feature vector (with a vocabulary and a direct index).
    pub feature_vector: Option<FeatureVector>,
    /// Time per stage.
    pub times: StageTimes,
}

impl Pipeline {
    /// A pipeline without vocabulary: preprocessing and features only.
    pub fn new(preprocessors: PreprocessorPair, extractor: Arc<dyn Extractor>) -> Self {
        Self {
            preprocessors,
            extractor,
            vocabulary: None,
            direct_index: DirectIndex::None,
            spec: None,
        }
    }

    /// Adds (or replaces) the vocabulary, which [`bow`](Self::bow), [`index`](Self::index)
    /// and [`query`](Self::query) need.
    pub fn with_vocabulary(mut self, vocabulary: Arc<Vocabulary>) -> Self {
        self.vocabulary = Some(vocabulary);
        self
    }

    /// Keeps a direct index (feature vectors `levels` above the leaves) in descriptions and
    /// in the databases [`index`](Self::index) builds (default [`DirectIndex::None`]).
    pub fn with_direct_index(mut self, direct_index: DirectIndex) -> Self {
        self.direct_index = direct_index;
        self
    }

    /// Records the spec the pipeline was built from; [`index`](Self::index) stores it in the
    /// database's manifest. [`PipelineSpec::build`] sets it.
    pub fn with_spec(mut self, spec: PipelineSpec) -> Self {
        self.spec = Some(spec);
        self
    }

    /// The preprocessors.
    pub fn preprocessors(&self) -> &PreprocessorPair {
        &self.preprocessors
    }

    /// The extractor.
    pub fn extractor(&self) -> &Arc<dyn Extractor> {
        &self.extractor
    }

    /// The vocabulary, if given.
    pub fn vocabulary(&self) -> Option<&Arc<Vocabulary>> {
        self.vocabulary.as_ref()
    }

    /// The direct index kept.
    pub fn direct_index(&self) -> DirectIndex {
        self.direct_index
    }

    /// The spec the pipeline was built from, if known.
    pub fn spec(&self) -> Option<&PipelineSpec> {
        self.spec.as_ref()
    }

    fn require_vocabulary(&self) -> Result<&Arc<Vocabulary>> {
        self.vocabulary.as_ref().ok_or_else(|| {
            Error::param(
                "vocabulary",
                "the pipeline has no vocabulary (give one with Pipeline::with_vocabulary)",
            )
        })
    }

    /// The 8-bit image of `frame` on the `role` side.
    pub fn preprocess(&self, frame: &ThermalFrame, role: Role) -> Result<GrayImage> {
        self.preprocessors.for_role(role).apply(frame)
    }

    /// The features of `frame` on the `role` side (an image with nothing to find gives none).
    pub fn features(&self, frame: &ThermalFrame, role: Role) -> Result<Features> {
        self.extractor.extract(&self.preprocess(frame, role)?)
    }

    /// The bag-of-words vector of `frame` on the `role` side.
    ///
    /// Fails with [`Error::InvalidParameter`] without a vocabulary.
    pub fn bow(&self, frame: &ThermalFrame, role: Role) -> Result<BowVector> {
        let vocabulary = self.require_vocabulary()?;
        Ok(vocabulary.transform(&self.features(frame, role)?.descriptors))
    }

    /// Every stage's output for `frame` on the `role` side: the features, and with a
    /// vocabulary the bag-of-words vector (and feature vector with a direct index); the
    /// preprocessed image too when `keep_image`.
    pub fn describe(
        &self,
        frame: &ThermalFrame,
        role: Role,
        keep_image: bool,
    ) -> Result<Description> {
        let t = Instant::now();
        let image = self.preprocessors.for_role(role).apply(frame)?;
        let preprocess = t.elapsed();
        let t = Instant::now();
        let features = self.extractor.extract(&image)?;
        let extract = t.elapsed();
        let t = Instant::now();
        let (bow, feature_vector) = match (&self.vocabulary, self.direct_index) {
            (None, _) => (None, None),
            (Some(v), DirectIndex::None) => (Some(v.transform(&features.descriptors)), None),
            (Some(v), DirectIndex::Levels(levels)) => {
                let (bow, fv) = v.transform_with_direct_index(&features.descriptors, levels);
                (Some(bow), Some(fv))
            }
        };
        let transform = t.elapsed();
        Ok(Description {
            image: keep_image.then_some(image),
            features,
            bow,
            feature_vector,
            times: StageTimes {
                preprocess,
                extract,
                transform,
            },
        })
    }

    /// [`describe`](Self::describe) of every frame of `frames` in parallel (rayon), passed
    /// with its index and frame to `each`, whose results come back in frame order. The
    /// first error stops the job.
    pub fn describe_all<S, T, F>(
        &self,
        frames: &S,
        role: Role,
        keep_image: bool,
        each: F,
    ) -> Result<Vec<T>>
    where
        S: FrameSource + ?Sized,
        T: Send,
        F: Fn(usize, &ThermalFrame, Description) -> Result<T> + Sync,
    {
        (0..frames.len())
            .into_par_iter()
            .map(|i| {
                let frame = frames.frame(i)?;
                let d = self.describe(&frame, role, keep_image)?;
                each(i, &frame, d)
            })
            .collect()
    }

    /// The features of every frame, in order, described in parallel; `progress` gets the
    /// stage of `role` ([`Stage::DatabaseFeatures`] or [`Stage::QueryFeatures`]).
    pub fn features_all<S: FrameSource + ?Sized>(
        &self,
        frames: &S,
        role: Role,
        progress: &dyn Progress,
    ) -> Result<Vec<Features>> {
        let counter = StageCounter::start(progress, None, role_stage(role), frames.len() as u64);
        (0..frames.len())
            .into_par_iter()
            .map(|i| {
                let f = self.features(&*frames.frame(i)?, role)?;
                counter.add(1);
                Ok(f)
            })
            .collect()
    }

    /// A database of every frame of `frames` on the database side, entry `i` being frame `i`
    /// (described in parallel, added in order), over the pipeline's vocabulary and direct
    /// index; its manifest records the pipeline's spec when known. `progress` gets
    /// [`Stage::DatabaseFeatures`].
    ///
    /// Fails with [`Error::InvalidParameter`] without a vocabulary, and with the first
    /// frame's error that cannot be decoded or described.
    pub fn index<S: FrameSource + ?Sized>(
        &self,
        frames: &S,
        progress: &dyn Progress,
    ) -> Result<Database> {
        let vocabulary = self.require_vocabulary()?;
        let mut db = Database::for_vocabulary(vocabulary, self.direct_index)?;
        if let Some(spec) = &self.spec {
            db.set_pipeline(Some(spec.clone()))?;
        }
        let counter =
            StageCounter::start(progress, None, Stage::DatabaseFeatures, frames.len() as u64);
        let described = self.describe_all(frames, Role::Database, false, |_, _, d| {
            counter.add(1);
            Ok(d)
        })?;
        for d in described {
            let bow = d.bow.expect("a pipeline with a vocabulary gives vectors");
            db.add(bow, d.feature_vector)?;
        }
        Ok(db)
    }

    /// The best `top_n` entries of `database` for `frame`, described on the query side.
    ///
    /// Fails with [`Error::InvalidParameter`] without a vocabulary or for a database over
    /// another word count, and with the frame's own errors.
    pub fn query(
        &self,
        database: &Database,
        frame: &ThermalFrame,
        top_n: usize,
    ) -> Result<Vec<QueryResult>> {
        let bow = self.bow(frame, Role::Query)?;
        database.query(&bow, top_n, None)
    }
}

/// The feature stage of frames on the `role` side.
fn role_stage(role: Role) -> Stage {
    match role {
        Role::Query => Stage::QueryFeatures,
        Role::Database => Stage::DatabaseFeatures,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::NoProgress;
    use crate::vocabulary::TrainParams;

    /// A textured frame: 4×4-pixel blocks of hashed intensity, a different pattern per
    /// `seed`.
    fn frame(seed: u32) -> ThermalFrame {
        let (w, h) = (160u32, 128u32);
        let counts = (0..w * h)
            .map(|i| {
                let (bx, by) = ((i % w) / 4, (i / w) / 4);
                let mut z = (bx as u64) | (by as u64) << 16 | (seed as u64) << 32;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
                (3000 + (z >> 52) % 2000) as u16
            })
            .collect();
        ThermalFrame::new(w, h, 14, counts).unwrap()
    }

    fn pipeline() -> Pipeline {
        PipelineSpec {
            features: 300,
            ..Default::default()
        }
        .build(&[], &Default::default())
        .unwrap()
    }

    #[test]
    fn index_then_query_finds_the_same_frame() {
        let frames: Vec<ThermalFrame> = (0..6).map(frame).collect();
        let p = pipeline();
        let features = p
            .features_all(&frames[..], Role::Database, &NoProgress)
            .unwrap();
        let descriptors: Vec<_> = features.into_iter().map(|f| f.descriptors).collect();
        // 10³ words: few enough to train on six frames, enough that words are not in every
        // frame (TF-IDF gives a word in every frame weight 0).
        let params = TrainParams {
            k: 10,
            depth: 3,
            ..Default::default()
        };
        let v = Arc::new(Vocabulary::train(&descriptors, &params, &NoProgress).unwrap());
        let p = p.with_vocabulary(v.clone());
        let db = p.index(&frames[..], &NoProgress).unwrap();
        assert_eq!(db.len(), 6);
        assert_eq!(
            db.pipeline(),
            Some(&PipelineSpec {
                features: 300,
                ..Default::default()
            })
        );
        for (i, f) in frames.iter().enumerate() {
            let hits = p.query(&db, f, 1).unwrap();
            assert_eq!(hits[0].entry, i as u32);
            // The pipeline's vector is the vocabulary's transform of the extractor's features.
            let manual = v.transform(&p.features(f, Role::Query).unwrap().descriptors);
            assert_eq!(p.bow(f, Role::Query).unwrap(), manual);
        }
    }

    #[test]
    fn without_vocabulary_bow_index_and_query_are_errors() {
        let p = pipeline();
        let f = frame(0);
        assert!(matches!(
            p.bow(&f, Role::Query),
            Err(Error::InvalidParameter {
                name: "vocabulary",
                ..
            })
        ));
        assert!(p.index(&[f][..], &NoProgress).is_err());
        let d = p.describe(&frame(1), Role::Database, true).unwrap();
        assert!(d.bow.is_none() && d.image.is_some() && !d.features.is_empty());
    }

    #[test]
    fn files_that_cannot_be_decoded_are_errors() {
        let p = pipeline();
        let missing = [std::path::PathBuf::from("/nonexistent/frame.png")];
        assert!(matches!(
            p.features_all(&missing[..], Role::Query, &NoProgress),
            Err(Error::Io { .. })
        ));
    }
}
