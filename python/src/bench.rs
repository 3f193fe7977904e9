//! Reference timings for `python/benches/overhead.py`: the same library calls as the Python
//! methods, looped in Rust inside the extension (same binary, same inputs, GIL released), so
//! that the bench can alternate Rust and Python samples and report the bindings' own cost.
//! Private (underscore names): not part of the package's API.

use std::hint::black_box;
use std::time::Instant;

use pyo3::prelude::*;
use thermal_vpr::bow::BowVector;
use thermal_vpr::features::Descriptor;

use crate::arrays::descriptors_from_array;
use crate::bow::PyBowVector;
use crate::database::PyDatabase;
use crate::errors::OrRaise;
use crate::vocabulary::PyVocabulary;

/// Registers the timing helpers.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_time_query, m)?)?;
    m.add_function(wrap_pyfunction!(_time_transform, m)?)?;
    Ok(())
}

/// Seconds for `passes` passes of `Database::query(q, top_n)` over `queries`, in Rust.
#[pyfunction]
fn _time_query(
    py: Python<'_>,
    database: &PyDatabase,
    queries: Vec<PyRef<'_, PyBowVector>>,
    top_n: usize,
    passes: usize,
) -> PyResult<f64> {
    let queries: Vec<BowVector> = queries.iter().map(|q| q.inner.clone()).collect();
    py.detach(|| -> PyResult<f64> {
        let db = database.read()?;
        let t0 = Instant::now();
        for _ in 0..passes {
            for q in &queries {
                black_box(db.query(black_box(q), top_n, None).or_raise()?);
            }
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}

/// Seconds for `passes` passes of the transform over `descriptors` (one `(N, 32)` array per
/// image), in Rust: `Vocabulary::transform` without `levels_up`, with the direct index
/// otherwise.
#[pyfunction]
#[pyo3(signature = (vocabulary, descriptors, passes, levels_up = None))]
fn _time_transform(
    py: Python<'_>,
    vocabulary: &PyVocabulary,
    descriptors: Vec<Bound<'_, PyAny>>,
    passes: usize,
    levels_up: Option<u32>,
) -> PyResult<f64> {
    let images: Vec<Vec<Descriptor>> = descriptors
        .iter()
        .map(descriptors_from_array)
        .collect::<PyResult<_>>()?;
    let v = &vocabulary.inner;
    Ok(py.detach(|| {
        let t0 = Instant::now();
        for _ in 0..passes {
            for d in &images {
                match levels_up {
                    None => {
                        black_box(v.transform(black_box(d)));
                    }
                    Some(l) => {
                        black_box(v.transform_with_direct_index(black_box(d), l));
                    }
                }
            }
        }
        t0.elapsed().as_secs_f64()
    }))
}
