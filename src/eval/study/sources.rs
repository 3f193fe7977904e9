//! Where a study's inputs come from: the training set of per-row vocabularies, the
//! vocabulary source, and the feature extractor with its description.

use std::path::PathBuf;
use std::sync::Arc;

use super::DEFAULT_SAMPLE_M;
use crate::dataset::{Dataset, Sequence};
use crate::error::Result;
use crate::features::orb::{KeypointSelection, OrbExtractor, OrbParams};
use crate::features::Extractor;
use crate::vocabulary::{TrainParams, Vocabulary};

/// The frames per-row vocabularies are trained on, and how.
#[derive(Clone, Debug)]
pub struct TrainingSet {
    /// The training sequences (not yet sampled).
    pub sequences: Vec<Sequence>,
    /// Clustering parameters (default k = 10, L = 5, TF-IDF, L1, seed 0).
    pub params: TrainParams,
    /// Spacing of the training frames, metres (default 2 m, [`SamplingRule::NearestKept`]).
    pub sample_m: f64,
    /// At most this many training frames, evenly spread over the sampled ones (default: no
    /// cap).
    pub max_frames: Option<usize>,
    /// Where trained vocabularies are cached (default: not cached).
    pub cache_dir: Option<PathBuf>,
}

impl TrainingSet {
    /// Training on `sequences` with the default parameters.
    pub fn new(sequences: Vec<Sequence>) -> Self {
        Self {
            sequences,
            params: TrainParams::default(),
            sample_m: DEFAULT_SAMPLE_M,
            max_frames: None,
            cache_dir: None,
        }
    }

    /// Training on the sequences `names` of `dataset` (resolved as
    /// [`Dataset::sequence`] does).
    pub fn from_dataset<S: AsRef<str>>(dataset: &Dataset, names: &[S]) -> Result<Self> {
        let sequences = names
            .iter()
            .map(|n| dataset.sequence(n.as_ref()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self::new(sequences))
    }

    /// Sets the clustering parameters.
    pub fn with_params(mut self, params: TrainParams) -> Self {
        self.params = params;
        self
    }

    /// Sets the training-frame spacing, metres.
    pub fn with_sample_m(mut self, sample_m: f64) -> Self {
        self.sample_m = sample_m;
        self
    }

    /// Caps the number of training frames.
    pub fn with_max_frames(mut self, max_frames: Option<usize>) -> Self {
        self.max_frames = max_frames;
        self
    }

    /// Caches trained vocabularies in `dir`.
    pub fn with_cache_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.cache_dir = Some(dir.into());
        self
    }
}

/// Where each row's vocabulary comes from.
#[derive(Clone, Debug)]
pub enum VocabularySource {
    /// One vocabulary file for every row (any format thermal-vpr reads, told from the
    /// content; see [`Vocabulary::load_any`]).
    File(PathBuf),
    /// One in-memory vocabulary for every row.
    Given(Arc<Vocabulary>),
    /// One vocabulary per row, trained on these frames with the row's database-side
    /// preprocessor.
    Train(TrainingSet),
}

/// A feature extractor and the description the report gives of it (which also keys the
/// vocabulary cache, so two different extractors must not share a description).
#[derive(Clone)]
pub struct ExtractorChoice {
    /// The extractor.
    pub extractor: Arc<dyn Extractor>,
    /// Its description.
    pub description: String,
}

impl std::fmt::Debug for ExtractorChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExtractorChoice")
            .field("description", &self.description)
            .finish_non_exhaustive()
    }
}

impl ExtractorChoice {
    /// The native ORB with `params`, described by [`describe_orb`].
    pub fn native(params: OrbParams) -> Result<Self> {
        Ok(Self {
            extractor: Arc::new(OrbExtractor::new(params)?),
            description: describe_orb("native ORB", &params),
        })
    }

    /// The evaluation's default: the native ORB with ORB-SLAM2's selection and 1000
    /// features ([`OrbParams::orbslam_defaults`]).
    pub fn default_orb() -> Self {
        Self::native(OrbParams::orbslam_defaults().with_n_features(1000))
            .expect("the ORB-SLAM defaults are valid")
    }
}

/// A one-line description of an ORB configuration, e.g. "native ORB, 1000 features, scale
/// 1.2, 8 levels, edge 19, ORB-SLAM2 selection (FAST 20, fallback 7, 30 px cells, quadtree)".
pub fn describe_orb(name: &str, p: &OrbParams) -> String {
    let selection = match p.selection {
        KeypointSelection::OpenCv {
            fast_threshold,
            score,
        } => format!("OpenCV selection (FAST {fast_threshold}, {score:?} score)"),
        KeypointSelection::OrbSlam {
            ini_threshold,
            min_threshold,
            cell_size,
        } => format!(
            "ORB-SLAM2 selection (FAST {ini_threshold}, fallback {min_threshold}, \
             {cell_size} px cells, quadtree)"
        ),
    };
    format!(
        "{name}, {} features, scale {}, {} levels, edge {}, {selection}",
        p.n_features, p.scale_factor, p.n_levels, p.edge_threshold
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orb_description_names_the_selection() {
        let d = describe_orb("native ORB", &OrbParams::orbslam_defaults());
        assert!(
            d.contains("1000 features") && d.contains("ORB-SLAM2"),
            "{d}"
        );
    }
}
