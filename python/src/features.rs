//! `Orb`: the ORB extractor (thermal-vpr's native implementation, bit-exact with OpenCV's
//! `cv::ORB` in `opencv` mode and with ORB-SLAM's `ORBextractor` in `orbslam` mode).

use pyo3::prelude::*;
use thermal_vpr::features::{Extractor, OrbExtractor, OrbParams};

use crate::arrays::{descriptors_to_array, gray_from_array, keypoints_to_array};
use crate::errors::{invalid, OrRaise};

/// An ORB extractor.
///
/// `mode` picks the keypoint selection: `"orbslam"` (FAST per grid cell with a lower
/// threshold as fallback, then a quadtree spread: ORB-SLAM's, the one low-contrast thermal
/// frames need) or `"opencv"` (`cv::ORB`'s best-N by Harris score). `n_features`,
/// `scale_factor`, `n_levels` and `edge_threshold` are the usual ORB parameters; left out,
/// they are the mode's defaults.
#[pyclass(module = "thermal_vpr", frozen)]
pub struct Orb {
    pub(crate) extractor: OrbExtractor,
}

#[pymethods]
impl Orb {
    #[new]
    #[pyo3(signature = (n_features = 1000, mode = "orbslam", *, scale_factor = None, n_levels = None, edge_threshold = None))]
    fn new(
        n_features: usize,
        mode: &str,
        scale_factor: Option<f32>,
        n_levels: Option<usize>,
        edge_threshold: Option<usize>,
    ) -> PyResult<Self> {
        let mut p = match mode {
            "orbslam" => OrbParams::orbslam_defaults(),
            "opencv" => OrbParams::opencv_defaults(),
            _ => {
                return Err(invalid(
                    "mode",
                    format!("{mode:?}: expected \"orbslam\" or \"opencv\""),
                ))
            }
        }
        .with_n_features(n_features);
        if let Some(s) = scale_factor {
            p = p.with_scale_factor(s);
        }
        if let Some(n) = n_levels {
            p = p.with_n_levels(n);
        }
        if let Some(e) = edge_threshold {
            p = p.with_edge_threshold(e);
        }
        Ok(Self {
            extractor: OrbExtractor::new(p).or_raise()?,
        })
    }

    /// Keypoints and descriptors of an 8-bit image (a `(H, W) uint8` array, for example a
    /// `Preprocessor`'s output): `(keypoints, descriptors)`, a structured array of
    /// `KEYPOINT_DTYPE` and an `(N, 32) uint8` array, index-aligned. An image without
    /// features gives two empty arrays.
    fn extract<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, numpy::PyArray2<u8>>)> {
        let image = gray_from_array(image)?;
        let f = py.detach(|| self.extractor.extract(&image)).or_raise()?;
        Ok((
            keypoints_to_array(py, &f.keypoints)?,
            descriptors_to_array(py, &f.descriptors),
        ))
    }

    /// The number of features asked for.
    #[getter]
    fn n_features(&self) -> usize {
        self.extractor.params().n_features
    }

    fn __repr__(&self) -> String {
        format!("Orb(n_features={})", self.extractor.params().n_features)
    }
}
