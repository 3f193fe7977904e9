//! `dataset.load_sequence`: a sequence folder (STheReO layout or the generic `frames/` +
//! `poses.csv`) as its frame paths, timestamps and positions.

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use thermal_vpr::dataset::{LoadOptions, SamplingRule, Sequence};

use crate::arrays::vec_to_array;
use crate::errors::OrRaise;

/// Registers the dataset functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySequence>()?;
    m.add_function(wrap_pyfunction!(load_sequence, m)?)?;
    Ok(())
}

/// A sequence of frames with poses: `name`, `root`, `layout` (`"sthereo"` or `"folder"`),
/// the frames' `files` (paths), `timestamps_ns` (`uint64`), `positions` (`(N, 2) float64`,
/// x and y in metres) and `yaw` (radians).
#[pyclass(name = "Sequence", module = "thermal_vpr.dataset", frozen)]
pub struct PySequence {
    inner: Sequence,
}

#[pymethods]
impl PySequence {
    /// The sequence's name (its folder's).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The sequence folder.
    #[getter]
    fn root(&self) -> PathBuf {
        self.inner.root.clone()
    }

    /// `"sthereo"` or `"folder"`.
    #[getter]
    fn layout(&self) -> &'static str {
        match self.inner.layout {
            thermal_vpr::dataset::Layout::Sthereo => "sthereo",
            thermal_vpr::dataset::Layout::Folder => "folder",
        }
    }

    /// The frames' image files, in order of travel.
    #[getter]
    fn files(&self) -> Vec<PathBuf> {
        self.inner.frames.iter().map(|f| f.path.clone()).collect()
    }

    /// The frames' timestamps in nanoseconds.
    #[getter]
    fn timestamps_ns<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        vec_to_array(
            py,
            self.inner.frames.iter().map(|f| f.timestamp_ns).collect(),
        )
    }

    /// The frames' x–y positions in metres, `(N, 2)`.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let xy = self.inner.positions_xy();
        Array2::from_shape_fn((xy.len(), 2), |(i, j)| xy[i][j]).into_pyarray(py)
    }

    /// The frames' headings in radians.
    #[getter]
    fn yaw<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_array(py, self.inner.frames.iter().map(|f| f.pose.yaw).collect())
    }

    /// The sequence thinned to one frame per `spacing_m` metres (a frame is kept when its
    /// nearest kept frame is at least that far: the study's sampling).
    fn sample_by_distance(&self, spacing_m: f64) -> PyResult<PySequence> {
        Ok(PySequence {
            inner: self
                .inner
                .sample_by_distance(spacing_m, SamplingRule::NearestKept)
                .or_raise()?,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Sequence({:?}, {} frames)",
            self.inner.name,
            self.inner.len()
        )
    }
}

/// Loads a sequence folder: the STheReO layout (`image/stereo_thermal_14_left/<ns>.png` and
/// `pose/global_pose.csv`) or the generic one (`frames/` and `poses.csv`), chosen by what the
/// folder holds. Frames are tied to poses as `tvpr eval` ties them.
#[pyfunction]
fn load_sequence(py: Python<'_>, path: PathBuf) -> PyResult<PySequence> {
    let inner = py
        .detach(|| Sequence::load(&path, &LoadOptions::default()))
        .or_raise()?;
    Ok(PySequence { inner })
}
