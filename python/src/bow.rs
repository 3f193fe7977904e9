//! `BowVector` and `FeatureVector`: what a vocabulary's transform gives (DBoW2's `BowVector`
//! and `FeatureVector`).

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use thermal_vpr::bow::{BowVector, FeatureVector};

use crate::arrays::vec_to_array;
use crate::errors::invalid;
use crate::parse;

/// A bag-of-words vector: word ids (strictly increasing) and their weights.
///
/// `words` is a `uint32` array and `weights` a `float64` array. `BowVector(words, weights)`
/// builds one from arrays (the words must be strictly increasing and the weights finite);
/// `bow[word]` is a word's weight (0 for a word not in the vector).
#[pyclass(name = "BowVector", module = "thermal_vpr", frozen)]
#[derive(Clone)]
pub struct PyBowVector {
    pub(crate) inner: BowVector,
}

#[pymethods]
impl PyBowVector {
    #[new]
    #[pyo3(signature = (words = None, weights = None))]
    fn new(
        words: Option<PyReadonlyArray1<'_, u32>>,
        weights: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let (words, weights) = match (words, weights) {
            (None, None) => {
                return Ok(Self {
                    inner: BowVector::new(),
                })
            }
            (Some(w), Some(v)) => (w, v),
            _ => {
                return Err(invalid(
                    "weights",
                    "give both words and weights, or neither",
                ))
            }
        };
        let words = words.as_array();
        let weights = weights.as_array();
        if words.len() != weights.len() {
            return Err(invalid(
                "weights",
                format!("{} words but {} weights", words.len(), weights.len()),
            ));
        }
        if let Some(v) = weights.iter().find(|v| !v.is_finite()) {
            return Err(invalid("weights", format!("weight {v} is not finite")));
        }
        let entries: Vec<(u32, f64)> = words.iter().copied().zip(weights.iter().copied()).collect();
        let inner = BowVector::from_sorted(entries)
            .ok_or_else(|| invalid("words", "word ids must be strictly increasing"))?;
        Ok(Self { inner })
    }

    /// Word ids, strictly increasing (`uint32`).
    #[getter]
    fn words<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        vec_to_array(py, self.inner.entries().iter().map(|e| e.0).collect())
    }

    /// The words' weights (`float64`), aligned with `words`.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_array(py, self.inner.entries().iter().map(|e| e.1).collect())
    }

    /// The similarity of two vectors under `scoring` (`l1`, `l2`, `chi2`, `kl`,
    /// `bhattacharyya` or `dot`), as a vocabulary with that scoring computes it.
    #[pyo3(signature = (other, scoring = "l1"))]
    fn score(&self, other: &PyBowVector, scoring: &str) -> PyResult<f64> {
        Ok(parse::scoring(scoring)?.score(&self.inner, &other.inner))
    }

    /// `{word: weight}`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for &(w, v) in self.inner.entries() {
            d.set_item(w, v)?;
        }
        Ok(d)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __getitem__(&self, word: u32) -> f64 {
        self.inner.get(word).unwrap_or(0.0)
    }

    fn __contains__(&self, word: u32) -> bool {
        self.inner.get(word).is_some()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyBowVector>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("BowVector({} words)", self.inner.len())
    }
}

/// A feature vector (DBoW2's direct index of one image): for each vocabulary node at
/// `levels_up` above the words, the indices of the image's features under it.
#[pyclass(name = "FeatureVector", module = "thermal_vpr", frozen)]
#[derive(Clone)]
pub struct PyFeatureVector {
    pub(crate) inner: FeatureVector,
}

#[pymethods]
impl PyFeatureVector {
    /// Node ids, strictly increasing (`uint32`).
    #[getter]
    fn nodes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        vec_to_array(py, self.inner.entries().iter().map(|e| e.0).collect())
    }

    /// The feature indices under `node` (`uint32`, increasing; empty when none).
    fn features<'py>(&self, py: Python<'py>, node: u32) -> Bound<'py, PyArray1<u32>> {
        vec_to_array(
            py,
            self.inner
                .get(node)
                .map(<[u32]>::to_vec)
                .unwrap_or_default(),
        )
    }

    /// `{node: [feature index, ...]}`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, f) in self.inner.entries() {
            d.set_item(*n, f.clone())?;
        }
        Ok(d)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyFeatureVector>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("FeatureVector({} nodes)", self.inner.len())
    }
}
