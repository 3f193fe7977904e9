//! A job's `progress` argument as a [`thermal_vpr::Progress`]: `thermal_vpr._progress.resolve`
//! turns it into a callable (tqdm bars, the user's callable, or nothing), which the job calls
//! with a `ProgressEvent` from whichever thread made progress, taking the GIL for the call.

use std::sync::Mutex;

use pyo3::prelude::*;
use thermal_vpr::progress::{Progress, ProgressEvent};

/// Reports to a Python callable. The first exception it raises is kept (later reports are
/// dropped) and raised by [`PyProgress::finish`] once the job has returned.
pub struct PyProgress {
    callback: Option<Py<PyAny>>,
    event_class: Option<Py<PyAny>>,
    error: Mutex<Option<PyErr>>,
}

impl PyProgress {
    /// The reporter for a job's `progress` argument (`None`, `False` or a callable).
    pub fn new(py: Python<'_>, progress: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let module = py.import("thermal_vpr._progress")?;
        let arg = match progress {
            Some(p) => p.clone(),
            None => py.None().into_bound(py),
        };
        let callback = module.call_method1("resolve", (arg,))?;
        let (callback, event_class) = if callback.is_none() {
            (None, None)
        } else {
            (
                Some(callback.unbind()),
                Some(module.getattr("ProgressEvent")?.unbind()),
            )
        };
        Ok(Self {
            callback,
            event_class,
            error: Mutex::new(None),
        })
    }

    /// After the job: closes the reporter (tqdm bars) and raises the callback's first
    /// exception, if any.
    pub fn finish(self, py: Python<'_>) -> PyResult<()> {
        if let Some(cb) = &self.callback {
            if cb.bind(py).hasattr("close")? {
                cb.bind(py).call_method0("close")?;
            }
        }
        match self.error.into_inner() {
            Ok(Some(e)) => Err(e),
            Err(poisoned) => match poisoned.into_inner() {
                Some(e) => Err(e),
                None => Ok(()),
            },
            Ok(None) => Ok(()),
        }
    }
}

impl Progress for PyProgress {
    fn report(&self, event: &ProgressEvent<'_>) {
        let (Some(cb), Some(class)) = (&self.callback, &self.event_class) else {
            return;
        };
        let Ok(mut error) = self.error.lock() else {
            return;
        };
        if error.is_some() {
            return;
        }
        Python::attach(|py| {
            let call = || -> PyResult<()> {
                let e = class.bind(py).call1((
                    event.task,
                    event.stage.name(),
                    event.done,
                    event.total,
                ))?;
                cb.bind(py).call1((e,))?;
                Ok(())
            };
            if let Err(e) = call() {
                *error = Some(e);
            }
        });
    }
}
