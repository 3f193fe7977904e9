//! Camera intrinsics from ROS `camera_info` YAML (as written by `camera_calibration` and by
//! OpenCV's `FileStorage`, which STheReO's `calibration/thermal_14bit_left.yaml` uses).
//!
//! # Accepted layout
//!
//! Top-level `key: value` entries, in any order; other keys are ignored.
//!
//! | quantity | keys tried | value |
//! |---|---|---|
//! | width, height | `image_width`/`width`, `image_height`/`height` | positive integer |
//! | camera matrix K | `camera_matrix`, `K`, `k` | 3×3 matrix, row-major |
//! | distortion | `distortion_coefficients`, `D`, `d` | matrix or list |
//! | model | `distortion_model` | text (`plumb_bob`, `equidistant`, …) |
//! | name | `camera_name` | text |
//!
//! A matrix is written either as a mapping with `rows`, `cols` and `data: [...]` — in block
//! style (the sub-keys indented on the following lines, optionally tagged `!!opencv-matrix`) or
//! flow style (`{rows: 3, cols: 3, data: [...]}`) — or as a bare list `[...]`. The `data` list
//! may span several lines. When `rows` and `cols` are given, the list must hold `rows·cols`
//! numbers.
//!
//! # Why a small parser and not a YAML crate
//!
//! OpenCV writes the directive `%YAML:1.0`, which is not a valid YAML directive (YAML's form is
//! `%YAML 1.1`), and the non-standard tag `!!opencv-matrix`; a conforming YAML parser must
//! have the first line stripped and the tag handled before it can deserialise such a file. The
//! subset above is all camera_info files use, so a line-based reader that names the file and
//! line of any bad value is simpler than pre-processing for a YAML crate, and adds no dependency.
//!
//! Parsing rules: `#` starts a comment at the start of a line or after a blank; lines starting
//! with `%` (directives) and `---`/`...` (document markers) are skipped; a line with no
//! indentation of the form `key: rest` starts an entry, and every following indented line
//! continues it.

use std::path::Path;

use super::table::read_text;
use crate::error::{Error, Result};

/// Pinhole intrinsics and lens distortion of one camera: the crate's one pinhole-camera type
/// (the synthetic world's camera, `synth::CameraParams`, wraps it).
///
/// Serialised (serde) with the size, focal lengths and principal point always present, and
/// `camera_name`, `skew`, `distortion_model` and `distortion` only when set (not `None`, not
/// 0, not empty); each of those reads back as its default when absent.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraIntrinsics {
    /// The camera's name in the file (`camera_name`), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_name: Option<String>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels (K\[0\]\[0\]).
    pub fx: f64,
    /// Focal length along y, pixels (K\[1\]\[1\]).
    pub fy: f64,
    /// Principal point x, pixels (K\[0\]\[2\]).
    pub cx: f64,
    /// Principal point y, pixels (K\[1\]\[2\]).
    pub cy: f64,
    /// Skew (K\[0\]\[1\]); 0 for every usual calibration.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub skew: f64,
    /// The distortion model named in the file (`plumb_bob` = OpenCV's k1, k2, p1, p2, k3;
    /// `equidistant` = fisheye k1..k4; …); `None` if the file does not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion_model: Option<String>,
    /// The distortion coefficients in file order (empty if none are given).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub distortion: Vec<f64>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl CameraIntrinsics {
    /// An ideal pinhole (no name, skew or distortion).
    pub fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self {
            camera_name: None,
            width,
            height,
            fx,
            fy,
            cx,
            cy,
            skew: 0.0,
            distortion_model: None,
            distortion: Vec::new(),
        }
    }

    /// The same camera at `width × height`: with `sx = width / self.width` and
    /// `sy = height / self.height`, `fx·sx`, `fy·sy`, `cx·sx`, `cy·sy`, `skew·sx`; the
    /// distortion (in normalised coordinates) is unchanged.
    pub fn scaled(&self, width: u32, height: u32) -> Self {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Self {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
            skew: self.skew * sx,
            ..self.clone()
        }
    }

    /// Whether the camera is an ideal pinhole: zero skew and every distortion coefficient 0.
    pub fn is_ideal_pinhole(&self) -> bool {
        self.skew == 0.0 && self.distortion.iter().all(|&d| d == 0.0)
    }

    /// Reads a camera_info YAML file. Errors name the file, and the line of a bad value.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_text(path)?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses camera_info YAML text; `source_name` names it in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Self> {
        let entries = entries(text);
        let find = |keys: &[&str]| entries.iter().find(|e| keys.contains(&e.key.as_str()));
        let missing = |what: &str| Error::format(source_name, format!("no {what} entry"));
        let bad = |e: &Entry, reason: String| {
            Error::format_at(
                source_name,
                format!("line {}", e.line),
                format!("{}: {reason}", e.key),
            )
        };

        let uint = |keys: &[&str], what: &str| -> Result<u32> {
            let e = find(keys).ok_or_else(|| missing(what))?;
            let v = scalar(&e.value);
            v.parse::<u32>()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| bad(e, format!("{v:?} is not a positive integer")))
        };
        let width = uint(&["image_width", "width"], "image_width")?;
        let height = uint(&["image_height", "height"], "image_height")?;

        let k_entry = find(&["camera_matrix", "K", "k"]).ok_or_else(|| missing("camera_matrix"))?;
        let k = matrix(&k_entry.value).map_err(|r| bad(k_entry, r))?;
        if k.len() != 9 {
            return Err(bad(
                k_entry,
                format!("{} numbers, a 3x3 matrix needs 9", k.len()),
            ));
        }
        let (fx, fy, cx, cy, skew) = (k[0], k[4], k[2], k[5], k[1]);
        if !(fx > 0.0 && fy > 0.0) || k.iter().any(|v| !v.is_finite()) {
            return Err(bad(
                k_entry,
                format!("fx {fx}, fy {fy}: focal lengths must be finite and positive"),
            ));
        }

        let distortion = match find(&["distortion_coefficients", "D", "d"]) {
            Some(e) => {
                let d = matrix(&e.value).map_err(|r| bad(e, r))?;
                if d.iter().any(|v| !v.is_finite()) {
                    return Err(bad(e, "non-finite coefficient".into()));
                }
                d
            }
            None => Vec::new(),
        };
        let text_value = |keys: &[&str]| {
            find(keys)
                .map(|e| scalar(&e.value).to_string())
                .filter(|s| !s.is_empty())
        };
        Ok(Self {
            camera_name: text_value(&["camera_name"]),
            skew,
            distortion_model: text_value(&["distortion_model"]),
            distortion,
            ..Self::pinhole(width, height, fx, fy, cx, cy)
        })
    }

    /// The camera matrix K, row-major.
    pub fn camera_matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.fx, self.skew, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }
}

/// One top-level `key: value` entry, continuation lines joined with spaces.
struct Entry {
    key: String,
    value: String,
    line: usize,
}

fn entries(text: &str) -> Vec<Entry> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out: Vec<Entry> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw.trim_end_matches('\r'));
        let trimmed = line.trim();
        if trimmed.is_empty()
            || trimmed.starts_with('%')
            || trimmed.starts_with("---")
            || trimmed.starts_with("...")
        {
            continue;
        }
        let top_level = !line.starts_with([' ', '\t']);
        match (top_level, line.split_once(':')) {
            (true, Some((key, rest))) => out.push(Entry {
                key: key.trim().to_string(),
                value: rest.trim().to_string(),
                line: i + 1,
            }),
            _ => {
                if let Some(e) = out.last_mut() {
                    e.value.push(' ');
                    e.value.push_str(trimmed);
                }
            }
        }
    }
    out
}

fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'#' && (i == 0 || bytes[i - 1] == b' ' || bytes[i - 1] == b'\t') {
            return &line[..i];
        }
    }
    line
}

/// A scalar value: tag removed, quotes removed.
fn scalar(value: &str) -> &str {
    let mut v = value.trim();
    if v.starts_with("!!") {
        v = v
            .split_once(char::is_whitespace)
            .map_or("", |(_, r)| r.trim());
    }
    for q in ['"', '\''] {
        if v.len() >= 2 && v.starts_with(q) && v.ends_with(q) {
            v = &v[1..v.len() - 1];
        }
    }
    v
}

/// The numbers of a matrix value (mapping with rows/cols/data, or a bare list).
fn matrix(value: &str) -> std::result::Result<Vec<f64>, String> {
    let (list_src, rows, cols) = match sub_key(value, "data") {
        Some(pos) => (
            &value[pos..],
            sub_int(value, "rows")?,
            sub_int(value, "cols")?,
        ),
        None => (value, None, None),
    };
    let open = list_src.find('[').ok_or("no [ ... ] list of numbers")?;
    let close = list_src[open..]
        .find(']')
        .ok_or("unterminated [ ... ] list")?
        + open;
    let inner = list_src[open + 1..close].trim();
    let numbers = if inner.is_empty() {
        Vec::new()
    } else {
        inner
            .split(',')
            .map(|s| {
                let s = s.trim();
                s.parse::<f64>()
                    .map_err(|_| format!("{s:?} is not a number"))
            })
            .collect::<std::result::Result<Vec<_>, _>>()?
    };
    if let (Some(r), Some(c)) = (rows, cols) {
        if r.checked_mul(c) != Some(numbers.len()) {
            return Err(format!("rows {r} x cols {c} but {} numbers", numbers.len()));
        }
    }
    Ok(numbers)
}

/// Byte offset just after `name:` as a whole word inside `value`.
fn sub_key(value: &str, name: &str) -> Option<usize> {
    let pat = format!("{name}:");
    let mut from = 0;
    while let Some(i) = value[from..].find(&pat) {
        let at = from + i;
        let word_start = at == 0 || {
            let b = value.as_bytes()[at - 1];
            !(b.is_ascii_alphanumeric() || b == b'_')
        };
        if word_start {
            return Some(at + pat.len());
        }
        from = at + pat.len();
    }
    None
}

fn sub_int(value: &str, name: &str) -> std::result::Result<Option<usize>, String> {
    let Some(pos) = sub_key(value, name) else {
        return Ok(None);
    };
    let rest = value[pos..].trim_start();
    let end = rest
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(rest.len());
    rest[..end]
        .parse::<usize>()
        .map(Some)
        .map_err(|_| format!("{name} is not an integer"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPENCV: &str = r"%YAML:1.0
---
image_width: 640
image_height: 512
camera_name: /stereo_thermal_14bit/left
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 4.2943288714549999e+02, 0., 3.1111923634459998e+02, 0.,
       4.2953142750190000e+02, 2.6612817575460002e+02, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -3.5808823350000002e-01, 9.9431845300000002e-02, 0., 0., 0. ]
max_value: 4600
";

    #[test]
    fn opencv_filestorage_layout() {
        let k = CameraIntrinsics::parse(OPENCV, "cam.yaml").unwrap();
        assert_eq!((k.width, k.height), (640, 512));
        assert!((k.fx - 429.432_887_145_5).abs() < 1e-9);
        assert!((k.fy - 429.5314275019).abs() < 1e-9);
        assert!((k.cx - 311.119_236_344_6).abs() < 1e-9);
        assert!((k.cy - 266.128_175_754_6).abs() < 1e-9);
        assert_eq!(k.distortion_model.as_deref(), Some("plumb_bob"));
        assert_eq!(k.distortion.len(), 5);
        assert!((k.distortion[0] + 0.358_088_233_5).abs() < 1e-12);
        assert_eq!(k.camera_name.as_deref(), Some("/stereo_thermal_14bit/left"));
    }

    #[test]
    fn ros_flow_and_bare_list_layouts() {
        let ros = "image_width: 320 # comment\nimage_height: 240\ncamera_name: \"lepton\"\n\
camera_matrix: {rows: 3, cols: 3, data: [200, 0, 160, 0, 201, 120, 0, 0, 1]}\n\
distortion_model: equidistant\ndistortion_coefficients:\n  rows: 1\n  cols: 4\n  data: [0.1, 0.2, 0.3, 0.4]\n";
        let k = CameraIntrinsics::parse(ros, "r").unwrap();
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (200.0, 201.0, 160.0, 120.0));
        assert_eq!(k.distortion, vec![0.1, 0.2, 0.3, 0.4]);
        assert_eq!(k.camera_name.as_deref(), Some("lepton"));

        let echo =
            "width: 64\nheight: 48\nD: []\nK: [50.0, 0.0, 32.0, 0.0, 50.0, 24.0, 0.0, 0.0, 1.0]\n";
        let k = CameraIntrinsics::parse(echo, "e").unwrap();
        assert_eq!((k.width, k.fx, k.cy), (64, 50.0, 24.0));
        assert!(k.distortion.is_empty() && k.distortion_model.is_none());
    }

    #[test]
    fn huge_matrix_dimensions_are_errors_not_overflows() {
        // rows × cols overflowed: a panic with overflow checks (`cargo test`), a wrapped
        // product in release.
        let huge = "image_width: 320\nimage_height: 240\n\
camera_matrix: {rows: 4294967296, cols: 4294967296, data: [200, 0, 160, 0, 201, 120, 0, 0, 1]}\n";
        assert!(CameraIntrinsics::parse(huge, "h").is_err());
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = CameraIntrinsics::parse(
            &OPENCV.replace("e+02, 0., 3.11", "e+02, zero, 3.11"),
            "c.yaml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("c.yaml (line 6)"), "{e}");
        let e =
            CameraIntrinsics::parse(&OPENCV.replace("cols: 5", "cols: 4"), "c.yaml").unwrap_err();
        assert!(e.to_string().contains("line 13"), "{e}");
        let e = CameraIntrinsics::parse(
            &OPENCV.replace("image_width: 640", "image_width: -3"),
            "c.yaml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = CameraIntrinsics::parse("image_width: 3\nimage_height: 3\n", "c.yaml").unwrap_err();
        assert!(e.to_string().contains("camera_matrix"), "{e}");
        let e = CameraIntrinsics::parse(&OPENCV.replace("4.2943288714549999e+02", "0"), "c.yaml")
            .unwrap_err();
        assert!(e.to_string().contains("focal"), "{e}");
    }
}
