//! The library's [`thermal_vpr::Error`] as Python exceptions.
//!
//! The classes are defined in Python (`thermal_vpr/_errors.py`), because each has two bases:
//! [`ThermalVprError`] and the built-in class Python users catch for it (`ValueError`,
//! `OSError`, `RuntimeError`). The message is the error's `Display`, unchanged.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;
use thermal_vpr::Error;

/// `Result<T, thermal_vpr::Error>` into `PyResult<T>`.
pub trait OrRaise<T> {
    /// The value, or the error as its Python exception.
    fn or_raise(self) -> PyResult<T>;
}

impl<T> OrRaise<T> for thermal_vpr::Result<T> {
    fn or_raise(self) -> PyResult<T> {
        self.map_err(to_py_err)
    }
}

/// The exception class of `e`: its name in `thermal_vpr._errors`, and the path to put in
/// `OSError.filename`.
fn class_of(e: &Error) -> (&'static str, Option<String>) {
    match e {
        Error::Io { path, .. } => ("FileError", Some(path.display().to_string())),
        Error::ImageDecode { path, .. } | Error::UnsupportedImage { path, .. } => {
            ("CorruptFileError", Some(path.display().to_string()))
        }
        Error::Dataset { path, .. } | Error::Model { path, .. } => {
            ("CorruptFileError", Some(path.display().to_string()))
        }
        Error::Format { source_name, .. } | Error::Checksum { source_name, .. } => {
            ("CorruptFileError", Some(source_name.clone()))
        }
        Error::VocabularyMismatch { source_name, .. } => {
            ("VocabularyMismatchError", Some(source_name.clone()))
        }
        Error::InvalidImage(_)
        | Error::InvalidParameter { .. }
        | Error::DescriptorLength { .. }
        | Error::Empty(_) => ("InvalidArgumentError", None),
        Error::OnnxRuntime(_) => ("OnnxRuntimeError", None),
        _ => ("ThermalVprError", None),
    }
}

/// The Python exception for `e`.
pub fn to_py_err(e: Error) -> PyErr {
    Python::attach(|py| {
        let (name, filename) = class_of(&e);
        let errno = match &e {
            Error::Io { source, .. } => source.raw_os_error(),
            _ => None,
        };
        let message = e.to_string();
        let build = || -> PyResult<PyErr> {
            let class = py.import("thermal_vpr._errors")?.getattr(name)?;
            let value = class.call1((message.clone(),))?;
            if let Some(f) = &filename {
                value.setattr("filename", f)?;
            }
            if let Some(n) = errno {
                value.setattr("errno", n)?;
            }
            Ok(PyErr::from_value(value))
        };
        // The classes are part of the package; if even they cannot be reached, the message
        // still is.
        build().unwrap_or_else(|_| PyRuntimeError::new_err(message))
    })
}

/// A `ValueError`-family exception ([`InvalidArgumentError`]) for a bad argument detected in
/// the bindings themselves.
pub fn invalid(name: &'static str, reason: impl std::fmt::Display) -> PyErr {
    to_py_err(Error::param(name, reason.to_string()))
}
