//! `Pipeline`: preprocessing, ORB and the vocabulary in one object, the way `tvpr index` and
//! `tvpr query` describe frames (the same `PipelineSpec`, recorded in the database).

use std::path::PathBuf;
use std::sync::Arc;

use numpy::PyArray2;
use pyo3::prelude::*;
use thermal_vpr::database::DirectIndex;
use thermal_vpr::pipeline::{Pipeline, PipelineSpec};
use thermal_vpr::preprocess::TranslatorOptions;
use thermal_vpr::ThermalFrame;

use crate::arrays::{
    descriptors_to_array, frame_from_array, gray_to_array, keypoints_to_array, ranked, Ranked,
};
use crate::bow::PyBowVector;
use crate::database::PyDatabase;
use crate::errors::{invalid, OrRaise};
use crate::parse;
use crate::progress::PyProgress;
use crate::vocabulary::PyVocabulary;

/// Frames given as a list: all arrays (`uint16`/`uint8`, shape (H, W)) or all paths.
pub enum FrameList {
    /// Decoded frames.
    Frames(Vec<ThermalFrame>),
    /// Image files, decoded on demand.
    Paths(Vec<PathBuf>),
}

impl FrameList {
    /// Reads a list of arrays or of paths (`str` or `os.PathLike`).
    pub fn extract(items: &[Bound<'_, PyAny>], bit_depth: Option<u8>) -> PyResult<Self> {
        let is_path =
            |b: &Bound<'_, PyAny>| b.extract::<PathBuf>().is_ok() && b.getattr("ndim").is_err();
        if !items.is_empty() && items.iter().all(is_path) {
            return Ok(Self::Paths(
                items.iter().map(|b| b.extract()).collect::<PyResult<_>>()?,
            ));
        }
        if items.iter().any(is_path) {
            return Err(invalid("frames", "give either arrays or paths, not both"));
        }
        Ok(Self::Frames(
            items
                .iter()
                .map(|f| frame_from_array(f, bit_depth))
                .collect::<PyResult<_>>()?,
        ))
    }

    /// The frames (paths decoded here).
    pub fn decode(&self) -> thermal_vpr::Result<Vec<ThermalFrame>> {
        use rayon::prelude::*;
        match self {
            Self::Frames(f) => Ok(f.clone()),
            Self::Paths(p) => p.par_iter().map(ThermalFrame::load).collect(),
        }
    }
}

/// Preprocessing, ORB and (optionally) a vocabulary: frames in, features, BoW vectors,
/// databases and query answers out, exactly as `tvpr index` and `tvpr query` compute them.
///
/// `preprocess` is a spec string (`minmax`, `percentile:1,99`, `shin`, `clahe`, ...);
/// `features` and `mode` configure ORB (`"orbslam"` or `"opencv"` selection). `reference`
/// (arrays or paths) gives `shin`, without arguments, the database frames its statistics
/// are pooled from. `direct_index_levels` makes `index` keep feature vectors.
#[pyclass(name = "Pipeline", module = "thermal_vpr", frozen)]
pub struct PyPipeline {
    inner: Pipeline,
    spec: PipelineSpec,
}

#[pymethods]
impl PyPipeline {
    #[new]
    #[pyo3(signature = (preprocess = "minmax", features = 1000, mode = "orbslam", vocabulary = None, *, reference = None, direct_index_levels = None, onnxruntime = None, bit_depth = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        preprocess: &str,
        features: usize,
        mode: &str,
        vocabulary: Option<&PyVocabulary>,
        reference: Option<Vec<Bound<'_, PyAny>>>,
        direct_index_levels: Option<u32>,
        onnxruntime: Option<PathBuf>,
        bit_depth: Option<u8>,
    ) -> PyResult<Self> {
        let spec = PipelineSpec {
            preprocess: preprocess.to_string(),
            features,
            selection: mode.parse().or_raise()?,
            ..PipelineSpec::default()
        };
        spec.validate().or_raise()?;
        let reference = FrameList::extract(&reference.unwrap_or_default(), bit_depth)?;
        let options = TranslatorOptions {
            onnxruntime,
            ..TranslatorOptions::default()
        };
        let mut inner = py
            .detach(|| -> thermal_vpr::Result<Pipeline> {
                let frames = if spec.needs_reference_frames()? {
                    reference.decode()?
                } else {
                    Vec::new()
                };
                let refs: Vec<&ThermalFrame> = frames.iter().collect();
                spec.build(&refs, &options)
            })
            .or_raise()?;
        if let Some(v) = vocabulary {
            inner = inner.with_vocabulary(v.inner.clone());
        }
        if let Some(l) = direct_index_levels {
            inner = inner.with_direct_index(DirectIndex::Levels(l));
        }
        Ok(Self { inner, spec })
    }

    /// The preprocessed 8-bit image of `frame` for `role`, as a `(H, W) uint8` array.
    #[pyo3(signature = (frame, role = "query", bit_depth = None))]
    fn preprocess<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
        role: &str,
        bit_depth: Option<u8>,
    ) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let frame = frame_from_array(frame, bit_depth)?;
        let role = parse::role(role)?;
        let image = py
            .detach(|| self.inner.preprocess(&frame, role))
            .or_raise()?;
        gray_to_array(py, image)
    }

    /// The ORB features of `frame` (preprocessed for `role`): `(keypoints, descriptors)`.
    #[pyo3(signature = (frame, role = "query", bit_depth = None))]
    fn features<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
        role: &str,
        bit_depth: Option<u8>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray2<u8>>)> {
        let frame = frame_from_array(frame, bit_depth)?;
        let role = parse::role(role)?;
        let f = py.detach(|| self.inner.features(&frame, role)).or_raise()?;
        Ok((
            keypoints_to_array(py, &f.keypoints)?,
            descriptors_to_array(py, &f.descriptors),
        ))
    }

    /// The BoW vector of `frame` (preprocessed for `role`); needs a vocabulary.
    #[pyo3(signature = (frame, role = "query", bit_depth = None))]
    fn bow(
        &self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        role: &str,
        bit_depth: Option<u8>,
    ) -> PyResult<PyBowVector> {
        let frame = frame_from_array(frame, bit_depth)?;
        let role = parse::role(role)?;
        let bow = py.detach(|| self.inner.bow(&frame, role)).or_raise()?;
        Ok(PyBowVector { inner: bow })
    }

    /// A database of `frames` (arrays, or image paths decoded on demand), entry i being
    /// frame i, described in parallel on the database side. Its manifest records this
    /// pipeline, and each entry's label is `labels[i]` (by default the path, for paths).
    #[pyo3(signature = (frames, labels = None, *, progress = None, bit_depth = None))]
    fn index(
        &self,
        py: Python<'_>,
        frames: Vec<Bound<'_, PyAny>>,
        labels: Option<Vec<String>>,
        progress: Option<&Bound<'_, PyAny>>,
        bit_depth: Option<u8>,
    ) -> PyResult<PyDatabase> {
        let vocabulary =
            self.inner.vocabulary().cloned().ok_or_else(|| {
                invalid("vocabulary", "the pipeline has no vocabulary to index with")
            })?;
        let list = FrameList::extract(&frames, bit_depth)?;
        let labels = match (labels, &list) {
            (Some(l), _) => {
                if l.len() != frames.len() {
                    return Err(invalid(
                        "labels",
                        format!("{} labels for {} frames", l.len(), frames.len()),
                    ));
                }
                Some(l)
            }
            (None, FrameList::Paths(p)) => {
                Some(p.iter().map(|p| p.to_string_lossy().into_owned()).collect())
            }
            (None, FrameList::Frames(_)) => None,
        };
        let reporter = PyProgress::new(py, progress)?;
        let result = py.detach(|| -> thermal_vpr::Result<_> {
            let mut db = match &list {
                FrameList::Frames(f) => self.inner.index(&f[..], &reporter)?,
                FrameList::Paths(p) => self.inner.index(&p[..], &reporter)?,
            };
            for (id, l) in (0u32..).zip(labels.into_iter().flatten()) {
                db.set_label(id, l)?;
            }
            Ok(db)
        });
        reporter.finish(py)?;
        Ok(PyDatabase::new_from(vocabulary, result.or_raise()?))
    }

    /// The `top_n` best entries of `database` for `frame` (described on the query side):
    /// `(ids, scores)`.
    #[pyo3(signature = (database, frame, top_n = 5, bit_depth = None))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        database: &PyDatabase,
        frame: &Bound<'py, PyAny>,
        top_n: usize,
        bit_depth: Option<u8>,
    ) -> PyResult<Ranked<'py>> {
        let frame = frame_from_array(frame, bit_depth)?;
        let results = py.detach(|| -> PyResult<_> {
            let db = database.read()?;
            self.inner.query(&db, &frame, top_n).or_raise()
        })?;
        Ok(ranked(py, &results))
    }

    /// The pipeline as the dict a database's manifest records.
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::json::to_python(py, &self.spec)
    }

    /// The vocabulary, if any.
    #[getter]
    fn vocabulary(&self) -> Option<PyVocabulary> {
        self.inner.vocabulary().map(|v| PyVocabulary {
            inner: Arc::clone(v),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Pipeline(preprocess={:?}, features={}, mode={:?})",
            self.spec.preprocess,
            self.spec.features,
            format!("{:?}", self.spec.selection).to_lowercase()
        )
    }
}
