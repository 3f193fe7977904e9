//! `synth.generate`: a synthetic day/night thermal world written in the STheReO layout, as
//! `tvpr synth` writes it.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use thermal_vpr::synth::{parse_drives, write_sthereo, Climate, World, WorldParams};

use crate::errors::{invalid, OrRaise};
use crate::progress::PyProgress;

/// Registers `generate`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    Ok(())
}

/// A list of names or one comma-separated string, as the CLI's comma-separated flag.
fn joined(value: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    match value {
        None => Ok(String::new()),
        Some(v) => {
            if let Ok(s) = v.extract::<String>() {
                Ok(s)
            } else {
                let items: Vec<String> = v
                    .extract()
                    .map_err(|_| invalid("times", "expected a string or a list of strings"))?;
                Ok(items.join(","))
            }
        }
    }
}

/// Generates a synthetic thermal world and writes one sequence per drive into `out`, in the
/// STheReO layout (`<prefix>_<drive>/image/stereo_thermal_14_left/*.png`, 14-bit counts,
/// poses and calibration): what `tvpr synth` writes.
///
/// `times` (e.g. `"morning,afternoon,evening"` or `["08:30", "23:15"]`), `days`, `sky`
/// (`clear`, `cirrus`, `overcast[:BASE_M]`, `fog[:VIS_M]`) and `surface` take the CLI's
/// values, lists or comma-separated strings. `params` is a dict of `WorldParams` (the JSON
/// form `tvpr synth --params` reads), which the other keywords then override; `demo` starts
/// from the demo's smaller world. Returns a summary: the route length and, per sequence,
/// its folder, hour and frame count.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (out, *, scene = None, seed = None, length_m = None, times = None, climate = None, days = None, sky = None, surface = None, demo = false, size = None, frame_rate = None, speed = None, hood = true, prefix = "synth", params = None, progress = None))]
fn generate<'py>(
    py: Python<'py>,
    out: PathBuf,
    scene: Option<&str>,
    seed: Option<u64>,
    length_m: Option<f64>,
    times: Option<&Bound<'py, PyAny>>,
    climate: Option<&str>,
    days: Option<&Bound<'py, PyAny>>,
    sky: Option<&Bound<'py, PyAny>>,
    surface: Option<&Bound<'py, PyAny>>,
    demo: bool,
    size: Option<(u32, u32)>,
    frame_rate: Option<f64>,
    speed: Option<f64>,
    hood: bool,
    prefix: &str,
    params: Option<&Bound<'py, PyAny>>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut p = match params {
        Some(d) => crate::json::from_python::<WorldParams>(py, d, "params")?,
        None if demo => WorldParams::demo(1),
        None => WorldParams::default(),
    };
    if demo && params.is_some() {
        let d = WorldParams::demo(p.seed);
        p.length_m = d.length_m;
        p.frame_rate_hz = d.frame_rate_hz;
    }
    if let Some(s) = seed {
        p.seed = s;
    }
    if let Some(k) = scene {
        p.scene = k.parse().or_raise()?;
    }
    if let Some(l) = length_m {
        p.length_m = l;
    }
    if let Some(r) = frame_rate {
        p.frame_rate_hz = r;
    }
    if let Some(v) = speed {
        p.speed_m_s = v;
    }
    if let Some((w, h)) = size {
        p.camera = p.camera.scaled(w, h);
    }
    if !hood {
        p.camera.hood = false;
    }
    if let Some(c) = climate {
        p.climate = Climate::named(c.parse().or_raise()?);
    }
    let times = match times {
        None => "morning,afternoon,evening".to_string(),
        Some(t) => joined(Some(t))?,
    };
    let drives =
        parse_drives(&times, &joined(days)?, &joined(sky)?, &joined(surface)?).or_raise()?;
    let reporter = PyProgress::new(py, progress)?;
    let result = py.detach(|| -> thermal_vpr::Result<_> {
        let world = World::generate(&p)?;
        let summary = write_sthereo(&world, &out, &drives, prefix, &reporter)?;
        Ok((world.route_length(), summary))
    });
    reporter.finish(py)?;
    let (route, summary) = result.or_raise()?;
    let d = PyDict::new(py);
    d.set_item("out", &out)?;
    d.set_item("route_length_m", route)?;
    d.set_item("thermal_seconds", summary.thermal_seconds)?;
    let mut seqs = Vec::new();
    for s in &summary.sequences {
        let e = PyDict::new(py);
        e.set_item("name", &s.name)?;
        e.set_item("path", out.join(&s.name))?;
        e.set_item("hour", s.hour)?;
        e.set_item("frames", s.frames)?;
        e.set_item("seconds", s.seconds)?;
        seqs.push(e);
    }
    d.set_item("sequences", seqs)?;
    Ok(d)
}
