//! `Preprocessor`: a thermal frame (counts) to the 8-bit image features are extracted from, by
//! the CLI's spec strings (`minmax`, `percentile:1,99`, `fixed:LO,HI`, `shin`,
//! `clahe[:CLIP[,TXxTY]]`, `histeq`, `translator:MODEL[:symmetric|:asymmetric]`).

use std::path::PathBuf;

use pyo3::prelude::*;
use thermal_vpr::preprocess::{PreprocessSpec, PreprocessorPair, TranslatorOptions};
use thermal_vpr::ThermalFrame;

use crate::arrays::{frame_from_array, gray_to_array};
use crate::errors::OrRaise;
use crate::parse;

/// Frames from a list of arrays (`uint16` or `uint8`, shape (H, W)).
pub fn frames_from_list(
    frames: &[Bound<'_, PyAny>],
    bit_depth: Option<u8>,
) -> PyResult<Vec<ThermalFrame>> {
    frames
        .iter()
        .map(|f| frame_from_array(f, bit_depth))
        .collect()
}

/// A preprocessor built from a spec string (the CLI's `--preprocess`).
///
/// `reference` is the list of database frames `shin` (without arguments) takes its pooled
/// statistics from; other specs ignore it. `onnxruntime` is the ONNX Runtime library (file or
/// folder) for `translator:` specs (default: `ORT_DYLIB_PATH`, then the `onnxruntime` Python
/// package). An asymmetric translator applies the model to queries only and min–max AGC to
/// database frames: `apply(frame, role=...)` picks the side.
#[pyclass(module = "thermal_vpr", frozen)]
pub struct Preprocessor {
    spec: String,
    pair: PreprocessorPair,
}

#[pymethods]
impl Preprocessor {
    #[new]
    #[pyo3(signature = (spec = "minmax", reference = None, *, onnxruntime = None, bit_depth = None))]
    fn new(
        py: Python<'_>,
        spec: &str,
        reference: Option<Vec<Bound<'_, PyAny>>>,
        onnxruntime: Option<PathBuf>,
        bit_depth: Option<u8>,
    ) -> PyResult<Self> {
        let parsed: PreprocessSpec = spec.parse().or_raise()?;
        let frames = frames_from_list(&reference.unwrap_or_default(), bit_depth)?;
        let options = TranslatorOptions {
            onnxruntime,
            ..TranslatorOptions::default()
        };
        let pair = py
            .detach(|| {
                let refs: Vec<&ThermalFrame> = frames.iter().collect();
                parsed.build(&refs, &options)
            })
            .or_raise()?;
        Ok(Self {
            spec: spec.to_string(),
            pair,
        })
    }

    /// The 8-bit image of `frame` (a `uint16` or `uint8` array, shape (H, W)) for `role`
    /// (`"query"` or `"database"`), as a `(H, W) uint8` array. `bit_depth` defaults to 16
    /// for `uint16` and 8 for `uint8`.
    #[pyo3(signature = (frame, role = "query", bit_depth = None))]
    fn apply<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
        role: &str,
        bit_depth: Option<u8>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<u8>>> {
        let frame = frame_from_array(frame, bit_depth)?;
        let p = self.pair.for_role(parse::role(role)?);
        let image = py.detach(|| p.apply(&frame)).or_raise()?;
        gray_to_array(py, image)
    }

    /// The spec string it was built from.
    #[getter]
    fn spec(&self) -> &str {
        &self.spec
    }

    /// The preprocessor's name for `role`.
    #[pyo3(signature = (role = "query"))]
    fn name(&self, role: &str) -> PyResult<String> {
        Ok(self.pair.for_role(parse::role(role)?).name())
    }

    /// True when queries and database frames are preprocessed alike.
    #[getter]
    fn is_symmetric(&self) -> bool {
        self.pair.is_same()
    }

    fn __repr__(&self) -> String {
        format!("Preprocessor({:?})", self.spec)
    }
}

/// `frame` (a `uint16` or `uint8` array) preprocessed by `spec` (the CLI's `--preprocess`),
/// as a `(H, W) uint8` array. A shortcut for `Preprocessor(spec).apply(frame)`.
#[pyfunction]
#[pyo3(signature = (frame, spec = "minmax", bit_depth = None))]
pub fn preprocess<'py>(
    py: Python<'py>,
    frame: &Bound<'py, PyAny>,
    spec: &str,
    bit_depth: Option<u8>,
) -> PyResult<Bound<'py, numpy::PyArray2<u8>>> {
    let p = Preprocessor::new(py, spec, None, None, bit_depth)?;
    p.apply(py, frame, "query", bit_depth)
}

/// Loads a PNG or TIFF frame (format from its content) as a `(H, W) uint16` array of counts,
/// with its bit depth: `(counts, bit_depth)`.
#[pyfunction]
pub fn load_frame<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, numpy::PyArray2<u16>>, u8)> {
    let frame = py.detach(|| ThermalFrame::load(&path)).or_raise()?;
    let depth = frame.bit_depth();
    Ok((crate::arrays::frame_to_array(py, frame), depth))
}

/// Saves an image atomically (a temporary file, then a rename) as PNG: a `uint16` array as
/// a 16-bit grey PNG of counts (checked against `bit_depth`, default 16), a `uint8` array as
/// an 8-bit grey PNG.
#[pyfunction]
#[pyo3(signature = (path, image, bit_depth = None))]
pub fn save_frame(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    bit_depth: Option<u8>,
) -> PyResult<()> {
    if image.extract::<numpy::PyReadonlyArray2<'_, u16>>().is_ok() {
        let frame = frame_from_array(image, bit_depth)?;
        return py.detach(|| frame.save_png16(&path)).or_raise();
    }
    let gray = crate::arrays::gray_from_array(image)?;
    py.detach(|| thermal_vpr::frame::save_gray_png(&gray, &path))
        .or_raise()
}
