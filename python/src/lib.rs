//! Python bindings of thermal-vpr: the extension module `thermal_vpr._native`, re-exported by
//! the `thermal_vpr` package (`python/thermal_vpr/__init__.py`).
//!
//! Every heavy call releases the GIL (`Python::detach`), so Python threads run in parallel;
//! errors become the exceptions of `thermal_vpr._errors` with the library's message; NumPy
//! arrays go in and out (see [`arrays`]).

mod arrays;
mod bench;
mod bow;
mod database;
mod dataset;
mod errors;
mod eval;
mod features;
mod json;
mod loop_closure;
mod parse;
mod pipeline;
mod preprocess;
mod progress;
mod synth;
mod vocabulary;

use pyo3::prelude::*;

/// thermal-vpr: place recognition on thermal-infrared images.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<preprocess::Preprocessor>()?;
    m.add_function(wrap_pyfunction!(preprocess::preprocess, m)?)?;
    m.add_function(wrap_pyfunction!(preprocess::load_frame, m)?)?;
    m.add_function(wrap_pyfunction!(preprocess::save_frame, m)?)?;
    m.add_class::<features::Orb>()?;
    m.add_class::<bow::PyBowVector>()?;
    m.add_class::<bow::PyFeatureVector>()?;
    m.add_class::<vocabulary::PyVocabulary>()?;
    m.add_class::<database::PyDatabase>()?;
    m.add_class::<pipeline::PyPipeline>()?;
    m.add_class::<loop_closure::PyLoopDetector>()?;
    m.add_class::<loop_closure::PyLoopCandidate>()?;
    m.add_class::<loop_closure::PyDetection>()?;
    dataset::register(m)?;
    eval::register(m)?;
    synth::register(m)?;
    bench::register(m)?;
    Ok(())
}
