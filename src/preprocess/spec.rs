//! Textual preprocessor specifications, shared by the command line and the evaluation:
//!
//! | spec | preprocessor |
//! |---|---|
//! | `minmax` | per-image min-max AGC ([`Rescale::MinMax`]) |
//! | `percentile:LO,HI` | min-max with percentile clipping, e.g. `percentile:1,99` |
//! | `fixed:LO,HI` | fixed window in counts, e.g. `fixed:2900,4600` |
//! | `shin` | Shin affine, moment matching to statistics of the database frames |
//! | `shin:mean=M,std=S[,k=K]` | Shin affine, moment matching to given statistics |
//! | `shin:ref=FILE[,fit=slope\|lsq]` | Shin affine fitted to a reference frame's pixels |
//! | `clahe[:CLIP[,TXxTY]]` | CLAHE after min-max (default clip 2.0, 8x8 tiles) |
//! | `histeq` | histogram equalisation of the raw counts |
//! | `translator:MODEL[:symmetric\|:asymmetric][:style=FILE\|SEED\|NAME]` | learned translator (feature `onnx`) |

use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use super::{
    Clahe, HistogramEqualisation, Preprocessor, PreprocessorPair, ReferenceStats, Rescale,
    ShinAffine, TranslatorOptions,
};
use crate::error::{Error, Result};
use crate::frame::ThermalFrame;

/// Where the Shin affine transform takes its reference from.
#[derive(Clone, Debug, PartialEq)]
pub enum ShinReference {
    /// Pooled statistics of the database frames (supplied when the preprocessor is built).
    Database,
    /// Given statistics; the window is `mean ± k·std`.
    Moments {
        /// Reference mean, counts.
        mean: f64,
        /// Reference standard deviation, counts.
        std: f64,
        /// Window half-width in standard deviations.
        k: f64,
    },
    /// A reference frame; the fit uses same-position pixels.
    Frame {
        /// The reference image file.
        path: PathBuf,
        /// Least squares instead of Shin's slope.
        least_squares: bool,
    },
}

/// Which frames a translator is applied to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum TranslatorMode {
    /// Queries and database are translated with one style.
    #[default]
    Symmetric,
    /// Only the query (night) side is translated; the database gets min-max AGC.
    Asymmetric,
}

/// The style code a translator runs with.
#[derive(Clone, Debug, PartialEq)]
pub enum StyleChoice {
    /// The model's default (a style saved beside it, else the zero code).
    Default,
    /// A style code file.
    File(PathBuf),
    /// A code drawn from N(0, I) with this seed.
    Seed(u64),
    /// A named style stored beside the model.
    Named(String),
}

/// A parsed preprocessor specification (see the module docs for the syntax).
#[derive(Clone, Debug, PartialEq)]
pub enum PreprocessSpec {
    /// A linear rescale (min-max, percentile or fixed).
    Rescale(Rescale),
    /// The Shin affine transform.
    Shin(ShinReference),
    /// CLAHE after min-max.
    Clahe {
        /// OpenCV clip limit.
        clip_limit: f64,
        /// Tiles across.
        tiles_x: u32,
        /// Tiles down.
        tiles_y: u32,
    },
    /// Histogram equalisation of the raw counts.
    HistEq,
    /// A learned ONNX translator.
    Translator {
        /// The ONNX model.
        model: PathBuf,
        /// Which side is translated.
        mode: TranslatorMode,
        /// The style code.
        style: StyleChoice,
    },
}

fn bad(spec: &str, why: impl std::fmt::Display) -> Error {
    Error::param("preprocess", format!("'{spec}': {why}"))
}

fn two_numbers(spec: &str, args: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = args.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [a, b] => {
            let a: f64 = a
                .parse()
                .map_err(|_| bad(spec, format!("'{a}' is not a number")))?;
            let b: f64 = b
                .parse()
                .map_err(|_| bad(spec, format!("'{b}' is not a number")))?;
            Ok((a, b))
        }
        _ => Err(bad(spec, "expected two numbers LO,HI")),
    }
}

impl FromStr for PreprocessSpec {
    type Err = Error;

    fn from_str(spec: &str) -> Result<Self> {
        let spec = spec.trim();
        let (kind, args) = match spec.split_once(':') {
            Some((k, a)) => (k, Some(a)),
            None => (spec, None),
        };
        match (kind.to_ascii_lowercase().as_str(), args) {
            ("minmax", None) => Ok(Self::Rescale(Rescale::MinMax)),
            ("percentile", Some(a)) => {
                let (lo, hi) = two_numbers(spec, a)?;
                Ok(Self::Rescale(Rescale::percentile(lo, hi)?))
            }
            ("percentile", None) => Ok(Self::Rescale(Rescale::percentile(1.0, 99.0)?)),
            ("fixed", Some(a)) => {
                let (lo, hi) = two_numbers(spec, a)?;
                Ok(Self::Rescale(Rescale::fixed(lo, hi)?))
            }
            ("shin", None) => Ok(Self::Shin(ShinReference::Database)),
            ("shin", Some(a)) => parse_shin(spec, a),
            ("clahe", args) => parse_clahe(spec, args),
            ("histeq", None) => Ok(Self::HistEq),
            ("translator", Some(a)) => parse_translator(spec, a),
            ("translator", None) => Err(bad(spec, "needs a model: translator:MODEL.onnx")),
            _ => Err(bad(
                spec,
                "expected minmax, percentile:LO,HI, fixed:LO,HI, shin, clahe, histeq or translator:MODEL",
            )),
        }
    }
}

fn parse_shin(spec: &str, args: &str) -> Result<PreprocessSpec> {
    let (mut mean, mut std, mut k, mut path, mut lsq) = (None, None, 2.5, None, false);
    for kv in args.split(',') {
        let (key, value) = kv
            .split_once('=')
            .ok_or_else(|| bad(spec, format!("'{kv}' is not key=value")))?;
        let num = || -> Result<f64> {
            value
                .trim()
                .parse()
                .map_err(|_| bad(spec, format!("'{value}' is not a number")))
        };
        match key.trim() {
            "mean" => mean = Some(num()?),
            "std" => std = Some(num()?),
            "k" => k = num()?,
            "ref" => path = Some(PathBuf::from(value.trim())),
            "fit" => {
                lsq = match value.trim() {
                    "slope" => false,
                    "lsq" => true,
                    other => return Err(bad(spec, format!("fit '{other}' is not slope or lsq"))),
                }
            }
            other => return Err(bad(spec, format!("unknown key '{other}'"))),
        }
    }
    match (mean, std, path) {
        (Some(mean), Some(std), None) => Ok(PreprocessSpec::Shin(ShinReference::Moments {
            mean,
            std,
            k,
        })),
        (None, None, Some(path)) => Ok(PreprocessSpec::Shin(ShinReference::Frame {
            path,
            least_squares: lsq,
        })),
        _ => Err(bad(spec, "give either mean=M,std=S or ref=FILE")),
    }
}

fn parse_clahe(spec: &str, args: Option<&str>) -> Result<PreprocessSpec> {
    let (mut clip_limit, mut tiles_x, mut tiles_y) = (2.0, 8, 8);
    if let Some(args) = args {
        let mut parts = args.split(',').map(str::trim);
        if let Some(c) = parts.next() {
            clip_limit = c
                .parse()
                .map_err(|_| bad(spec, format!("clip limit '{c}' is not a number")))?;
        }
        if let Some(t) = parts.next() {
            let (x, y) = t
                .split_once(['x', 'X'])
                .ok_or_else(|| bad(spec, format!("tiles '{t}' is not TXxTY")))?;
            tiles_x = x.parse().map_err(|_| bad(spec, "bad tile count"))?;
            tiles_y = y.parse().map_err(|_| bad(spec, "bad tile count"))?;
        }
        if parts.next().is_some() {
            return Err(bad(spec, "expected clahe[:CLIP[,TXxTY]]"));
        }
    }
    Clahe::new(Rescale::MinMax, clip_limit, tiles_x, tiles_y)?;
    Ok(PreprocessSpec::Clahe {
        clip_limit,
        tiles_x,
        tiles_y,
    })
}

fn parse_translator(spec: &str, args: &str) -> Result<PreprocessSpec> {
    let mut parts = args.split(':');
    let model = PathBuf::from(parts.next().unwrap_or_default());
    if model.as_os_str().is_empty() {
        return Err(bad(spec, "empty model path"));
    }
    let (mut mode, mut style) = (TranslatorMode::Symmetric, StyleChoice::Default);
    for p in parts {
        match p {
            "symmetric" => mode = TranslatorMode::Symmetric,
            "asymmetric" => mode = TranslatorMode::Asymmetric,
            s if s.starts_with("style=") => {
                let v = &s["style=".len()..];
                style = if let Ok(seed) = v.parse::<u64>() {
                    StyleChoice::Seed(seed)
                } else if v.contains('/') || v.contains('.') {
                    StyleChoice::File(PathBuf::from(v))
                } else {
                    StyleChoice::Named(v.to_string())
                };
            }
            other => return Err(bad(spec, format!("unknown translator option '{other}'"))),
        }
    }
    Ok(PreprocessSpec::Translator { model, mode, style })
}

impl PreprocessSpec {
    /// A short label for reports ("minmax", "shin", "clahe", "translator-symmetric", ...).
    pub fn label(&self) -> String {
        match self {
            Self::Rescale(r) => r.name(),
            Self::Shin(_) => "shin".into(),
            Self::Clahe { .. } => "clahe".into(),
            Self::HistEq => "histeq".into(),
            Self::Translator { mode, .. } => match mode {
                TranslatorMode::Symmetric => "translator-symmetric".into(),
                TranslatorMode::Asymmetric => "translator-asymmetric".into(),
            },
        }
    }

    /// Builds the preprocessors of both roles. Classical specs give the same preprocessor
    /// to queries and database frames (see [`build_classical`](Self::build_classical) for
    /// `database`); a translator spec loads the model with `translator` options and gives
    /// the pair of its mode (`translator::Translator::pair`).
    /// Without the `onnx` feature a translator spec is an [`Error::InvalidParameter`] that
    /// names the feature.
    pub fn build(
        &self,
        database: &[&ThermalFrame],
        translator: &TranslatorOptions,
    ) -> Result<PreprocessorPair> {
        match self {
            Self::Translator { model, mode, style } => {
                build_translator(model, *mode, style, translator)
            }
            _ => Ok(PreprocessorPair::same(self.build_classical(database)?)),
        }
    }

    /// Builds a classical preprocessor. `database` supplies the reference frames for
    /// `shin` (moment matching to their pooled statistics); it is not used otherwise.
    /// Translator specs need [`build`](Self::build) and give an [`Error::InvalidParameter`]
    /// here.
    pub fn build_classical(&self, database: &[&ThermalFrame]) -> Result<Arc<dyn Preprocessor>> {
        Ok(match self {
            Self::Rescale(r) => Arc::new(*r),
            Self::HistEq => Arc::new(HistogramEqualisation),
            Self::Clahe {
                clip_limit,
                tiles_x,
                tiles_y,
            } => Arc::new(Clahe::new(
                Rescale::MinMax,
                *clip_limit,
                *tiles_x,
                *tiles_y,
            )?),
            Self::Shin(ShinReference::Database) => {
                if database.is_empty() {
                    return Err(Error::param(
                        "preprocess",
                        "'shin' takes its reference from database frames; here there are none \
                         (use shin:mean=M,std=S or shin:ref=FILE)",
                    ));
                }
                Arc::new(ShinAffine::moments(
                    ReferenceStats::from_frames(database.iter().copied())?,
                    2.5,
                )?)
            }
            Self::Shin(ShinReference::Moments { mean, std, k }) => Arc::new(ShinAffine::moments(
                ReferenceStats {
                    mean: *mean,
                    std: *std,
                },
                *k,
            )?),
            Self::Shin(ShinReference::Frame {
                path,
                least_squares,
            }) => {
                let reference = Arc::new(ThermalFrame::load(path)?);
                let built = if *least_squares {
                    ShinAffine::least_squares(reference)
                } else {
                    ShinAffine::shin_slope(reference)
                };
                // The reference's own problems name it (a flat frame, ...).
                Arc::new(built.map_err(|e| match e {
                    Error::InvalidParameter { name, reason } => {
                        Error::param(name, format!("Shin reference {}: {reason}", path.display()))
                    }
                    other => other,
                })?)
            }
            Self::Translator { .. } => {
                return Err(Error::param(
                    "preprocess",
                    "translator specs give one preprocessor per role: use PreprocessSpec::build",
                ))
            }
        })
    }
}

#[cfg(feature = "onnx")]
fn build_translator(
    model: &std::path::Path,
    mode: TranslatorMode,
    style: &StyleChoice,
    options: &TranslatorOptions,
) -> Result<PreprocessorPair> {
    let translator = super::translator::Translator::load(model, style, options)?;
    Ok(Arc::new(translator).pair(mode))
}

#[cfg(not(feature = "onnx"))]
fn build_translator(
    model: &std::path::Path,
    _mode: TranslatorMode,
    _style: &StyleChoice,
    _options: &TranslatorOptions,
) -> Result<PreprocessorPair> {
    Err(Error::param(
        "preprocess",
        format!(
            "translator:{} needs thermal-vpr built with the `onnx` feature \
             (cargo build --features onnx)",
            model.display()
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_documented_form() {
        let ok = [
            "minmax",
            "percentile:1,99",
            "percentile",
            "fixed:2900,4600",
            "shin",
            "shin:mean=4000,std=300",
            "shin:mean=4000,std=300,k=3",
            "shin:ref=a.png,fit=lsq",
            "clahe",
            "clahe:3",
            "clahe:2.5,4x6",
            "histeq",
            "translator:m.onnx",
            "translator:m.onnx:asymmetric:style=3",
            "translator:m.onnx:symmetric:style=styles/a.json",
        ];
        for s in ok {
            s.parse::<PreprocessSpec>()
                .unwrap_or_else(|e| panic!("{s}: {e}"));
        }
        let bad = [
            "",
            "nope",
            "minmax:1",
            "fixed:5",
            "fixed:9,1",
            "percentile:a,b",
            "shin:mean=1",
            "shin:x=1",
            "clahe:-1",
            "clahe:2,8",
            "clahe:2,0x8",
            "translator",
            "translator:m:foo",
        ];
        for s in bad {
            assert!(s.parse::<PreprocessSpec>().is_err(), "{s} should not parse");
        }
        assert_eq!(
            "translator:m.onnx:asymmetric:style=night"
                .parse::<PreprocessSpec>()
                .unwrap(),
            PreprocessSpec::Translator {
                model: "m.onnx".into(),
                mode: TranslatorMode::Asymmetric,
                style: StyleChoice::Named("night".into())
            }
        );
    }

    #[test]
    fn classical_specs_build_one_preprocessor_for_both_roles() {
        let spec: PreprocessSpec = "clahe".parse().unwrap();
        let pair = spec.build(&[], &TranslatorOptions::default()).unwrap();
        assert!(pair.is_same());
        assert_eq!(pair.query.name(), spec.build_classical(&[]).unwrap().name());
        let t: PreprocessSpec = "translator:m.onnx".parse().unwrap();
        assert!(t.build_classical(&[]).is_err());
    }

    #[test]
    #[cfg(not(feature = "onnx"))]
    fn translator_without_the_feature_names_it() {
        let t: PreprocessSpec = "translator:m.onnx:asymmetric".parse().unwrap();
        let e = t.build(&[], &TranslatorOptions::default()).unwrap_err();
        assert!(matches!(e, Error::InvalidParameter { .. }));
        assert!(e.to_string().contains("`onnx` feature"), "{e}");
    }

    #[test]
    fn shin_needs_database_frames() {
        let spec: PreprocessSpec = "shin".parse().unwrap();
        assert!(spec.build_classical(&[]).is_err());
        let f = ThermalFrame::new(4, 1, 16, vec![1, 2, 3, 4]).unwrap();
        assert!(spec.build_classical(&[&f]).is_ok());
    }
}
