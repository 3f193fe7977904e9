//! Parameter structs and results as Python dicts and lists, through their serde JSON form
//! (the form the library's files use: `results.json`, loop-detector state, manifests).

use pyo3::prelude::*;

use crate::errors::invalid;

/// `value` as the Python object `json.loads` gives for its JSON form.
pub fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).expect("serialisable");
    py.import("json")?.call_method1("loads", (text,))
}

/// A `T` from a Python object of its JSON form (unknown fields are refused where `T`
/// refuses them); errors are `InvalidArgumentError`s naming the argument `name`.
pub fn from_python<T: serde::de::DeserializeOwned>(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &'static str,
) -> PyResult<T> {
    let text: String = py
        .import("json")?
        .call_method1("dumps", (value,))
        .map_err(|e| invalid(name, e))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| invalid(name, e))
}
