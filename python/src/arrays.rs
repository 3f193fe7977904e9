//! NumPy arrays in and out: frames (`uint16` or `uint8`, shape (H, W)), 8-bit images,
//! descriptors (`(N, 32) uint8`) and keypoints (a structured array of `KEYPOINT_DTYPE`).
//!
//! Outputs hand their buffers to NumPy without a copy (`into_pyarray`) where the Rust value
//! owns one in NumPy's layout (images, ids, scores). Inputs are read in place when
//! C-contiguous, and copied (once) into the owned buffers the library's types need otherwise.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict};
use thermal_vpr::features::{Descriptor, KeyPoint};
use thermal_vpr::{GrayImage, ThermalFrame};

use crate::errors::{invalid, OrRaise};

/// Size in bytes of one keypoint record (`KEYPOINT_DTYPE`: five `<f4` and a `u1`).
const KEYPOINT_RECORD: usize = 21;

/// A frame from a 2-D `uint16` or `uint8` array. `bit_depth` defaults to 16 for `uint16` and
/// to 8 for `uint8`; every count must fit in it.
pub fn frame_from_array(array: &Bound<'_, PyAny>, bit_depth: Option<u8>) -> PyResult<ThermalFrame> {
    if let Ok(a) = array.extract::<PyReadonlyArray2<'_, u16>>() {
        let (h, w) = dims(&a)?;
        let data = match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        };
        return ThermalFrame::new(w, h, bit_depth.unwrap_or(16), data).or_raise();
    }
    if let Ok(a) = array.extract::<PyReadonlyArray2<'_, u8>>() {
        let (h, w) = dims(&a)?;
        let data = a.as_array().iter().map(|&v| u16::from(v)).collect();
        return ThermalFrame::new(w, h, bit_depth.unwrap_or(8), data).or_raise();
    }
    Err(invalid(
        "frame",
        format!(
            "expected a 2-D uint16 or uint8 array, got {}",
            describe(array)
        ),
    ))
}

/// An 8-bit image from a 2-D `uint8` array.
pub fn gray_from_array(array: &Bound<'_, PyAny>) -> PyResult<GrayImage> {
    let a = array.extract::<PyReadonlyArray2<'_, u8>>().map_err(|_| {
        invalid(
            "image",
            format!("expected a 2-D uint8 array, got {}", describe(array)),
        )
    })?;
    let (h, w) = dims(&a)?;
    let data = match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    };
    Ok(GrayImage::from_raw(w, h, data).expect("w × h bytes"))
}

/// An 8-bit image as a `(H, W) uint8` array (no copy).
pub fn gray_to_array<'py>(py: Python<'py>, image: GrayImage) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let (w, h) = image.dimensions();
    let a =
        Array2::from_shape_vec((h as usize, w as usize), image.into_raw()).expect("w × h bytes");
    Ok(a.into_pyarray(py))
}

/// A frame's counts as a `(H, W) uint16` array (no copy).
pub fn frame_to_array<'py>(py: Python<'py>, frame: ThermalFrame) -> Bound<'py, PyArray2<u16>> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    Array2::from_shape_vec((h, w), frame.into_counts())
        .expect("w × h counts")
        .into_pyarray(py)
}

/// Descriptors from an `(N, 32) uint8` array (any empty 2-D `uint8` array is no descriptors);
/// read in place when C-contiguous, and copied once into the 32-byte-aligned `Descriptor`s.
pub fn descriptors_from_array(array: &Bound<'_, PyAny>) -> PyResult<Vec<Descriptor>> {
    let a = array.extract::<PyReadonlyArray2<'_, u8>>().map_err(|_| {
        invalid(
            "descriptors",
            format!("expected an (N, 32) uint8 array, got {}", describe(array)),
        )
    })?;
    let shape = a.shape();
    if shape[1] != 32 && shape[0] != 0 {
        return Err(to_len_err(shape[1]));
    }
    match a.as_slice() {
        Ok(s) => Descriptor::from_rows(s).or_raise(),
        Err(_) => {
            let flat: Vec<u8> = a.as_array().iter().copied().collect();
            Descriptor::from_rows(&flat).or_raise()
        }
    }
}

fn to_len_err(got: usize) -> PyErr {
    crate::errors::to_py_err(thermal_vpr::Error::DescriptorLength { expected: 32, got })
}

/// Descriptors as an `(N, 32) uint8` array.
pub fn descriptors_to_array<'py>(
    py: Python<'py>,
    descriptors: &[Descriptor],
) -> Bound<'py, PyArray2<u8>> {
    let flat: Vec<u8> = descriptors.iter().flat_map(|d| d.0).collect();
    Array2::from_shape_vec((descriptors.len(), 32), flat)
        .expect("n × 32 bytes")
        .into_pyarray(py)
}

/// Keypoints as a structured array of `thermal_vpr.KEYPOINT_DTYPE`.
pub fn keypoints_to_array<'py>(
    py: Python<'py>,
    keypoints: &[KeyPoint],
) -> PyResult<Bound<'py, PyAny>> {
    let mut bytes = Vec::with_capacity(keypoints.len() * KEYPOINT_RECORD);
    for k in keypoints {
        for v in [k.x, k.y, k.size, k.angle, k.response] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.push(k.octave);
    }
    let dtype = py.import("thermal_vpr._types")?.getattr("KEYPOINT_DTYPE")?;
    let buffer = PyByteArray::new(py, &bytes);
    py.import("numpy")?
        .call_method1("frombuffer", (buffer, dtype))
}

/// Keypoints from a structured array with fields `x` and `y` (required) and `size`, `angle`,
/// `response` and `octave` (optional: 31, 0, 0 and 0), such as `KEYPOINT_DTYPE`, or from an
/// `(N, 2)` array of (x, y).
pub fn keypoints_from_array(py: Python<'_>, array: &Bound<'_, PyAny>) -> PyResult<Vec<KeyPoint>> {
    let np = py.import("numpy")?;
    let a = np.call_method1("asarray", (array,))?;
    let names = a.getattr("dtype")?.getattr("names")?;
    let field = |name: &str, default: f64| -> PyResult<Vec<f64>> {
        let present = !names.is_none() && names.contains(name)?;
        if present {
            let kwargs = PyDict::new(py);
            kwargs.set_item("dtype", "float64")?;
            let col = np.call_method("ascontiguousarray", (a.get_item(name)?,), Some(&kwargs))?;
            col.call_method0("tolist")?.extract()
        } else {
            let n: usize = a.len()?;
            Ok(vec![default; n])
        }
    };
    let (xs, ys) = if names.is_none() {
        let shape: Vec<usize> = a.getattr("shape")?.extract()?;
        if shape.len() != 2 || shape[1] != 2 {
            return Err(invalid(
                "keypoints",
                format!(
                    "expected a structured array with fields x and y (KEYPOINT_DTYPE) or an \
                     (N, 2) array of (x, y), got {}",
                    describe(array)
                ),
            ));
        }
        let xy: Vec<[f64; 2]> = np
            .call_method1("asarray", (a.clone(), "float64"))?
            .call_method0("tolist")?
            .extract()?;
        (
            xy.iter().map(|p| p[0]).collect(),
            xy.iter().map(|p| p[1]).collect(),
        )
    } else {
        if !names.contains("x")? || !names.contains("y")? {
            return Err(invalid(
                "keypoints",
                "the structured array has no x or no y field",
            ));
        }
        (field("x", 0.0)?, field("y", 0.0)?)
    };
    let n = xs.len();
    let (size, angle, response, octave) = if names.is_none() {
        (vec![31.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n])
    } else {
        (
            field("size", 31.0)?,
            field("angle", 0.0)?,
            field("response", 0.0)?,
            field("octave", 0.0)?,
        )
    };
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let o = octave[i];
        if !(0.0..=255.0).contains(&o) || o.fract() != 0.0 {
            return Err(invalid(
                "keypoints",
                format!("octave {o} of keypoint {i} is not in 0..=255"),
            ));
        }
        out.push(KeyPoint {
            x: xs[i] as f32,
            y: ys[i] as f32,
            size: size[i] as f32,
            angle: angle[i] as f32,
            response: response[i] as f32,
            octave: o as u8,
        });
    }
    Ok(out)
}

/// A query's answer: entry ids (`uint32`) and scores (`float64`), best first.
pub type Ranked<'py> = (Bound<'py, PyArray1<u32>>, Bound<'py, PyArray1<f64>>);

/// A batch's answers: `(Q, N)` entry ids (`int64`, -1 as padding) and scores (`float64`, NaN
/// as padding).
pub type RankedBatch<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>);

/// Query results as [`Ranked`] arrays.
pub fn ranked<'py>(py: Python<'py>, results: &[thermal_vpr::QueryResult]) -> Ranked<'py> {
    (
        vec_to_array(py, results.iter().map(|r| r.entry).collect()),
        vec_to_array(py, results.iter().map(|r| r.score).collect()),
    )
}

/// An `(N,)` array from a vector (no copy).
pub fn vec_to_array<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    v.into_pyarray(py)
}

/// Height and width of a 2-D array, as `u32`.
fn dims<T: numpy::Element>(a: &PyReadonlyArray2<'_, T>) -> PyResult<(u32, u32)> {
    let s = a.shape();
    let h = u32::try_from(s[0]).map_err(|_| invalid("frame", "more than 2³² rows"))?;
    let w = u32::try_from(s[1]).map_err(|_| invalid("frame", "more than 2³² columns"))?;
    Ok((h, w))
}

/// "a 3-D float32 array", "list", ... for error messages.
pub fn describe(value: &Bound<'_, PyAny>) -> String {
    let ndim = value
        .getattr("ndim")
        .ok()
        .and_then(|n| n.extract::<usize>().ok());
    let dtype = value.getattr("dtype").ok().map(|d| d.to_string());
    match (ndim, dtype) {
        (Some(n), Some(d)) => format!("a {n}-D {d} array"),
        _ => value
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "an object".into()),
    }
}
