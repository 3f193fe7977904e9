//! What a translator model takes and gives, checked once when it is loaded.
//!
//! Two kinds of image-to-image generator are accepted:
//!
//! * **MUNIT-type** (`thermal_vpr.kind = munit`): an image input `x` `[1, C, H, W]` and a style
//!   input `s` `[1, D, 1, 1]` (or `[1, D]`), both f32; output `y` `[1, C', H', W']`;
//! * **CycleGAN-type** (`thermal_vpr.kind = cyclegan`): the image input only.
//!
//! C and C' must be 1 or 3, the batch dimension 1 (or symbolic). Sizes come from the graph's
//! input shapes; where a dimension is symbolic (dynamic) it is taken from the ONNX
//! `metadata_props` the training side writes — `thermal_vpr.channels`, `thermal_vpr.height`,
//! `thermal_vpr.width`, `thermal_vpr.style_dim` — and where both exist they must agree.
//! `thermal_vpr.input_range` (`"-1,1"`; default `[-1, 1]`) is the input's value range and is
//! taken as the output's too. `thermal_vpr.top_crop` (a fraction in `(0, 1]`, absent: none)
//! is the top part of a frame's rows the model sees (see [`InputLayout::kept_rows`]). With two inputs, the style input is the one named `s` or
//! `style`, else the one shaped `[1, D, 1, 1]` / `[1, D]`. Anything else — another rank, 2
//! channels, a non-f32 tensor, a dynamic spatial size without metadata, a kind that
//! contradicts the inputs — is an [`Error::Model`] naming the model file.
//!
//! The checks work on a [`TensorDesc`] list, independent of ONNX Runtime, so that they can be
//! tested on their own; [`Translator`](super::Translator) fills it from the session.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::mapping::InputLayout;
use crate::error::{Error, Result};

/// One graph input or output as the model declares it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TensorDesc {
    /// The tensor's name.
    pub name: String,
    /// Its element type: `"f32"` for the only accepted one, else a description.
    pub element: String,
    /// Its dimensions; negative for a symbolic (dynamic) one. `None` for a non-tensor value.
    pub shape: Option<Vec<i64>>,
}

/// Which kind of generator a model is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// Content + style: needs a style code of `style_dim` values.
    Munit {
        /// Length of the style code.
        style_dim: usize,
    },
    /// Image only (CycleGAN, or any generator without a style input).
    CycleGan,
}

/// The validated interface of a translator model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// The model file.
    pub path: PathBuf,
    /// MUNIT-type or CycleGAN-type.
    pub kind: ModelKind,
    /// The image input's name.
    pub image_input: String,
    /// The style input's name and shape, for MUNIT-type models.
    pub style_input: Option<(String, Vec<i64>)>,
    /// The output's name (the graph's first output).
    pub output: String,
    /// Channels, size and value range of the image input.
    pub layout: InputLayout,
    /// The model's `thermal_vpr.*` metadata (and any other `metadata_props`).
    pub metadata: BTreeMap<String, String>,
}

impl ModelInfo {
    /// Checks a model's declared inputs, outputs and metadata (see the module docs).
    pub fn from_description(
        path: &Path,
        inputs: &[TensorDesc],
        outputs: &[TensorDesc],
        metadata: BTreeMap<String, String>,
    ) -> Result<Self> {
        let err = |reason: String| Error::Model {
            path: path.to_path_buf(),
            reason,
        };
        let meta_usize = |key: &str| -> Result<Option<usize>> {
            match metadata.get(key) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&n| n > 0)
                    .map(Some)
                    .ok_or_else(|| {
                        err(format!("metadata {key} = '{v}' is not a positive integer"))
                    }),
            }
        };
        for t in inputs.iter().chain(outputs) {
            if t.shape.is_none() {
                return Err(err(format!("'{}' is not a tensor", t.name)));
            }
            if t.element != "f32" {
                return Err(err(format!(
                    "'{}' has element type {}, expected f32",
                    t.name, t.element
                )));
            }
        }
        let shape = |t: &TensorDesc| t.shape.clone().unwrap_or_default();
        let describe = |t: &TensorDesc| format!("'{}' {:?}", t.name, shape(t));

        // Which input is the style code.
        let is_style_shape = |s: &[i64]| match s {
            [n, _] => *n == 1 || *n < 0,
            [n, _, h, w] => (*n == 1 || *n < 0) && *h == 1 && *w == 1,
            _ => false,
        };
        let (image, style) = match inputs {
            [x] => (x, None),
            [a, b] => {
                let named = |t: &TensorDesc| t.name == "s" || t.name == "style";
                if named(b) && !named(a) {
                    (a, Some(b))
                } else if named(a) && !named(b) {
                    (b, Some(a))
                } else if is_style_shape(&shape(b)) && !is_style_shape(&shape(a)) {
                    (a, Some(b))
                } else if is_style_shape(&shape(a)) && !is_style_shape(&shape(b)) {
                    (b, Some(a))
                } else {
                    return Err(err(format!(
                        "cannot tell the image input from the style input among {} and {}",
                        describe(a),
                        describe(b)
                    )));
                }
            }
            [] => return Err(err("the graph has no input".into())),
            more => {
                return Err(err(format!(
                    "expected an image input and at most a style input, found {} inputs",
                    more.len()
                )))
            }
        };

        // The image input: [1, C, H, W].
        let xs = shape(image);
        let [n, c, h, w] = xs[..] else {
            return Err(err(format!(
                "image input {} has rank {}, expected 4 ([1, C, H, W])",
                describe(image),
                xs.len()
            )));
        };
        if n > 1 || n == 0 {
            return Err(err(format!(
                "image input {} has batch {n}, expected 1",
                describe(image)
            )));
        }
        let dim = |value: i64, key: &str, what: &str| -> Result<usize> {
            let meta = meta_usize(key)?;
            match (value, meta) {
                (v, Some(m)) if v > 0 && v as usize != m => Err(err(format!(
                    "image input {} has {what} {v} but metadata {key} = {m}",
                    describe(image)
                ))),
                (v, _) if v > 0 => Ok(v as usize),
                (0, _) => Err(err(format!("image input {} has {what} 0", describe(image)))),
                (_, Some(m)) => Ok(m),
                (_, None) => Err(err(format!(
                    "image input {} has a dynamic {what} and the model has no {key} metadata",
                    describe(image)
                ))),
            }
        };
        let channels = dim(c, "thermal_vpr.channels", "channel count")?;
        if channels != 1 && channels != 3 {
            return Err(err(format!(
                "image input {} has {channels} channels, expected 1 or 3",
                describe(image)
            )));
        }
        let height = dim(h, "thermal_vpr.height", "height")?;
        let width = dim(w, "thermal_vpr.width", "width")?;

        // The style input: [1, D, 1, 1] or [1, D].
        let style_input = match style {
            None => None,
            Some(s) => {
                let ss = shape(s);
                if !is_style_shape(&ss) {
                    return Err(err(format!(
                        "style input {} is not shaped [1, D, 1, 1] or [1, D]",
                        describe(s)
                    )));
                }
                let d = ss[1];
                let meta = meta_usize("thermal_vpr.style_dim")?;
                let style_dim = match (d, meta) {
                    (d, Some(m)) if d > 0 && d as usize != m => {
                        return Err(err(format!(
                            "style input {} has {d} values but metadata \
                             thermal_vpr.style_dim = {m}",
                            describe(s)
                        )))
                    }
                    (d, _) if d > 0 => d as usize,
                    (_, Some(m)) => m,
                    (_, None) => {
                        return Err(err(format!(
                            "style input {} has a dynamic length and the model has no \
                             thermal_vpr.style_dim metadata",
                            describe(s)
                        )))
                    }
                };
                let mut fixed = ss.clone();
                fixed[0] = 1;
                fixed[1] = style_dim as i64;
                Some((s.name.clone(), fixed, style_dim))
            }
        };
        let kind = match &style_input {
            Some((_, _, d)) => ModelKind::Munit { style_dim: *d },
            None => ModelKind::CycleGan,
        };
        match metadata.get("thermal_vpr.kind").map(|k| k.trim()) {
            None => {}
            Some("munit") if matches!(kind, ModelKind::Munit { .. }) => {}
            Some("cyclegan") if kind == ModelKind::CycleGan => {}
            Some(k @ ("munit" | "cyclegan")) => {
                return Err(err(format!(
                    "metadata says thermal_vpr.kind = {k} but the graph has {}",
                    if style_input.is_some() {
                        "a style input"
                    } else {
                        "no style input"
                    }
                )))
            }
            Some(other) => {
                return Err(err(format!(
                    "metadata thermal_vpr.kind = '{other}' is not munit or cyclegan"
                )))
            }
        }
        let top_crop = match metadata.get("thermal_vpr.top_crop") {
            None => None,
            Some(v) => match v.trim().parse::<f64>() {
                Ok(f) if f > 0.0 && f <= 1.0 => Some(f),
                _ => {
                    return Err(err(format!(
                        "metadata thermal_vpr.top_crop = '{v}' is not a fraction in (0, 1]"
                    )))
                }
            },
        };
        let range = match metadata.get("thermal_vpr.input_range") {
            None => (-1.0, 1.0),
            Some(v) => parse_range(v).ok_or_else(|| {
                err(format!(
                    "metadata thermal_vpr.input_range = '{v}' is not 'LO,HI' with LO < HI"
                ))
            })?,
        };

        // The output: the first graph output, [1, C', H', W'] with C' in {1, 3}.
        let out = outputs
            .first()
            .ok_or_else(|| err("the graph has no output".into()))?;
        let ys = shape(out);
        if ys.len() != 4 {
            return Err(err(format!(
                "output {} has rank {}, expected 4 ([1, C, H, W])",
                describe(out),
                ys.len()
            )));
        }
        if ys[1] > 0 && ys[1] != 1 && ys[1] != 3 {
            return Err(err(format!(
                "output {} has {} channels, expected 1 or 3",
                describe(out),
                ys[1]
            )));
        }
        Ok(Self {
            path: path.to_path_buf(),
            kind,
            image_input: image.name.clone(),
            style_input: style_input.map(|(n, s, _)| (n, s)),
            output: out.name.clone(),
            layout: InputLayout {
                channels,
                height,
                width,
                range,
                top_crop,
            },
            metadata,
        })
    }

    /// The style code length, for MUNIT-type models.
    pub fn style_dim(&self) -> Option<usize> {
        match self.kind {
            ModelKind::Munit { style_dim } => Some(style_dim),
            ModelKind::CycleGan => None,
        }
    }
}

/// Parses `"LO,HI"` (brackets and spaces allowed) with finite `LO < HI`.
fn parse_range(text: &str) -> Option<(f32, f32)> {
    let t = text
        .trim()
        .trim_start_matches(['[', '('])
        .trim_end_matches([']', ')']);
    let (a, b) = t.split_once(',')?;
    let (a, b): (f32, f32) = (a.trim().parse().ok()?, b.trim().parse().ok()?);
    (a.is_finite() && b.is_finite() && a < b).then_some((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(name: &str, shape: &[i64]) -> TensorDesc {
        TensorDesc {
            name: name.into(),
            element: "f32".into(),
            shape: Some(shape.to_vec()),
        }
    }

    fn meta(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (format!("thermal_vpr.{k}"), v.to_string()))
            .collect()
    }

    fn info(
        inputs: &[TensorDesc],
        outputs: &[TensorDesc],
        m: &[(&str, &str)],
    ) -> Result<ModelInfo> {
        ModelInfo::from_description(Path::new("dir/model.onnx"), inputs, outputs, meta(m))
    }

    fn assert_model_err(r: Result<ModelInfo>, needle: &str) {
        let e = r.unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Model { .. }), "{e:?}");
        assert!(msg.contains("dir/model.onnx"), "{msg}");
        assert!(msg.contains(needle), "'{needle}' not in: {msg}");
    }

    #[test]
    fn munit_and_cyclegan_shapes() {
        let y = [t("y", &[1, 1, 64, 80])];
        let m = info(&[t("x", &[1, 1, 64, 80]), t("s", &[1, 8, 1, 1])], &y, &[]).unwrap();
        assert_eq!(m.kind, ModelKind::Munit { style_dim: 8 });
        assert_eq!(m.style_input, Some(("s".into(), vec![1, 8, 1, 1])));
        assert_eq!(
            (m.layout.channels, m.layout.height, m.layout.width),
            (1, 64, 80)
        );
        assert_eq!(m.layout.range, (-1.0, 1.0));
        // Style found by shape when the names say nothing, and first.
        let m = info(&[t("code", &[1, 5]), t("img", &[1, 3, 16, 24])], &y, &[]).unwrap();
        assert_eq!(m.kind, ModelKind::Munit { style_dim: 5 });
        assert_eq!(m.image_input, "img");
        let m = info(&[t("x", &[1, 3, 16, 24])], &y, &[("kind", "cyclegan")]).unwrap();
        assert_eq!(m.kind, ModelKind::CycleGan);
        assert_eq!(m.style_dim(), None);
    }

    #[test]
    fn dynamic_dims_need_metadata_and_must_agree_with_it() {
        let y = [t("y", &[-1, 3, -1, -1])];
        let x = [t("x", &[-1, 3, -1, -1]), t("s", &[1, -1, 1, 1])];
        assert_model_err(info(&x, &y, &[("style_dim", "8")]), "dynamic height");
        let m = info(
            &x,
            &y,
            &[
                ("height", "400"),
                ("width", "640"),
                ("style_dim", "8"),
                ("kind", "munit"),
            ],
        )
        .unwrap();
        assert_eq!((m.layout.height, m.layout.width), (400, 640));
        assert_eq!(m.style_dim(), Some(8));
        assert_eq!(m.style_input.unwrap().1, vec![1, 8, 1, 1]);
        assert_model_err(
            info(&x, &y, &[("height", "400"), ("width", "640")]),
            "style_dim",
        );
        let fixed = [t("x", &[1, 1, 64, 80])];
        assert_model_err(
            info(&fixed, &y, &[("height", "65")]),
            "metadata thermal_vpr.height",
        );
        assert_model_err(info(&fixed, &y, &[("channels", "3")]), "channel");
        assert_model_err(
            info(&fixed, &y, &[("width", "x")]),
            "not a positive integer",
        );
    }

    #[test]
    fn wrong_interfaces_are_model_errors() {
        let y = [t("y", &[1, 1, 8, 8])];
        assert_model_err(info(&[t("x", &[1, 8, 8])], &y, &[]), "rank 3");
        assert_model_err(info(&[t("x", &[1, 2, 8, 8])], &y, &[]), "2 channels");
        assert_model_err(info(&[t("x", &[4, 1, 8, 8])], &y, &[]), "batch 4");
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8])], &[t("y", &[1, 64])], &[]),
            "rank 2",
        );
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8])], &[t("y", &[1, 4, 8, 8])], &[]),
            "4 channels",
        );
        assert_model_err(info(&[t("x", &[1, 1, 8, 8])], &[], &[]), "no output");
        assert_model_err(info(&[], &y, &[]), "no input");
        let mut u8_in = t("x", &[1, 1, 8, 8]);
        u8_in.element = "u8".into();
        assert_model_err(info(&[u8_in], &y, &[]), "element type u8");
        assert_model_err(
            info(&[t("a", &[1, 1, 8, 8]), t("b", &[1, 1, 8, 8])], &y, &[]),
            "cannot tell",
        );
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8]), t("s", &[1, 8, 2, 2])], &y, &[]),
            "style input",
        );
        let three = [t("x", &[1, 1, 8, 8]), t("s", &[1, 8]), t("z", &[1, 8])];
        assert_model_err(info(&three, &y, &[]), "3 inputs");
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8])], &y, &[("kind", "munit")]),
            "no style input",
        );
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8])], &y, &[("kind", "pix2pix")]),
            "pix2pix",
        );
        assert_model_err(
            info(&[t("x", &[1, 1, 8, 8])], &y, &[("input_range", "1,-1")]),
            "input_range",
        );
    }

    #[test]
    fn ranges_parse() {
        assert_eq!(parse_range("-1,1"), Some((-1.0, 1.0)));
        assert_eq!(parse_range(" [0, 1] "), Some((0.0, 1.0)));
        assert_eq!(parse_range("1,1"), None);
        assert_eq!(parse_range("nan,1"), None);
        assert_eq!(parse_range("1"), None);
    }
}
