//! Style codes for MUNIT-type translators.
//!
//! A MUNIT decoder renders the content of a night frame in the look selected by a style code
//! `s ∈ R^D` (D = 8 in MUNIT; input `s` of shape `[1, D, 1, 1]`). MUNIT's `test.py` draws
//! `s ~ N(0, I)`; the paper tried five such random codes. A code comes from:
//!
//! * a **styles file** (JSON), either `{"code": [D floats]}` or
//!   `{"style_dim": D, "codes": {"name": [D floats], ...}, "default": "name"}` (`style_dim`
//!   and `default` optional; `default` may also be a code). The training side writes
//!   `styles.json` beside the model with codes `seed0`…`seed4` (`torch.randn` draws) and
//!   optionally `day_mean`;
//! * a **seed**, through our own generator [`seeded_style`] (not `torch.randn`: the codes
//!   `seedK` of a styles file are reachable by name, `style=seedK`);
//! * a **name**, looked up in the styles file beside the model: `<model stem>.styles.json`,
//!   else `styles.json` in the model's folder;
//! * by **default**: the styles file's default (its `"default"` field, else a code named
//!   `default`, else its only code) if there is a styles file beside the model, otherwise the
//!   zero code (the mean of the prior N(0, I)).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::preprocess::StyleChoice;
use crate::rng::SplitMix64;

/// The contents of a styles file: named codes, all of one length.
#[derive(Clone, Debug, PartialEq)]
pub struct StyleBook {
    /// The file it was read from.
    pub source: PathBuf,
    /// Code length (from `style_dim`, else from the codes).
    pub style_dim: usize,
    /// The named codes (`{"code": [...]}` is stored under the name `code`).
    pub codes: BTreeMap<String, Vec<f32>>,
    /// The name of the default code, if the file has one.
    pub default: Option<String>,
}

impl StyleBook {
    /// Reads and validates a styles file (see the module docs). Errors are
    /// [`Error::Io`] or [`Error::Format`] naming the file: not JSON, no codes, a value that is
    /// not a finite number, codes of different lengths or not of length `style_dim`, a
    /// default that names no code.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses the text of a styles file; `source` names it in errors.
    pub fn parse(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref().to_path_buf();
        let name = source.display().to_string();
        let bad = |why: String| Error::format(name.clone(), why);
        let doc: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let obj = doc
            .as_object()
            .ok_or_else(|| bad("expected a JSON object".into()))?;
        let vector = |what: &str, v: &serde_json::Value| -> Result<Vec<f32>> {
            let items = v
                .as_array()
                .ok_or_else(|| bad(format!("{what}: expected an array of numbers")))?;
            items
                .iter()
                .map(|x| {
                    x.as_f64()
                        .map(|f| f as f32)
                        .filter(|f| f.is_finite())
                        .ok_or_else(|| bad(format!("{what}: {x} is not a finite number")))
                })
                .collect()
        };
        let mut codes = BTreeMap::new();
        if let Some(code) = obj.get("code") {
            codes.insert("code".to_string(), vector("code", code)?);
        }
        if let Some(map) = obj.get("codes") {
            let map = map
                .as_object()
                .ok_or_else(|| bad("codes: expected an object of name: [numbers]".into()))?;
            for (k, v) in map {
                codes.insert(k.clone(), vector(&format!("code '{k}'"), v)?);
            }
        }
        let mut default = None;
        match obj.get("default") {
            None => {}
            Some(serde_json::Value::String(s)) => {
                if !codes.contains_key(s) {
                    return Err(bad(format!("default '{s}' names no code")));
                }
                default = Some(s.clone());
            }
            Some(v) => {
                let code = vector("default", v)?;
                codes.insert("default".to_string(), code);
                default = Some("default".to_string());
            }
        }
        if default.is_none() {
            if codes.contains_key("default") {
                default = Some("default".into());
            } else if codes.len() == 1 {
                default = codes.keys().next().cloned();
            }
        }
        if codes.is_empty() {
            return Err(bad(
                "holds no style code (expected \"code\" or \"codes\")".into()
            ));
        }
        let declared = match obj.get("style_dim") {
            None => None,
            Some(v) => Some(
                v.as_u64()
                    .filter(|&d| d > 0)
                    .ok_or_else(|| bad(format!("style_dim {v} is not a positive integer")))?
                    as usize,
            ),
        };
        let style_dim = declared.unwrap_or_else(|| codes.values().next().map_or(0, Vec::len));
        if let Some((k, v)) = codes.iter().find(|(_, v)| v.len() != style_dim) {
            return Err(bad(format!(
                "code '{k}' has {} values, expected {style_dim}",
                v.len()
            )));
        }
        Ok(Self {
            source,
            style_dim,
            codes,
            default,
        })
    }

    /// Where a styles file for `model` is looked for, in order: `<stem>.styles.json`, then
    /// `styles.json`, in the model's folder.
    pub fn paths_beside(model: &Path) -> [PathBuf; 2] {
        let dir = model.parent().unwrap_or(Path::new(""));
        let stem = model
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        [
            dir.join(format!("{stem}.styles.json")),
            dir.join("styles.json"),
        ]
    }

    /// The styles file beside `model` (the first of [`paths_beside`](Self::paths_beside) that
    /// exists); `Ok(None)` if neither exists.
    pub fn beside_model(model: &Path) -> Result<Option<Self>> {
        for candidate in Self::paths_beside(model) {
            if candidate.is_file() {
                return Self::load(&candidate).map(Some);
            }
        }
        Ok(None)
    }

    /// The code called `name`.
    pub fn get(&self, name: &str) -> Option<&[f32]> {
        self.codes.get(name).map(Vec::as_slice)
    }

    /// The default code, if the file names one (see the module docs).
    pub fn default_code(&self) -> Option<&[f32]> {
        self.default.as_deref().and_then(|n| self.get(n))
    }

    fn names(&self) -> String {
        self.codes.keys().cloned().collect::<Vec<_>>().join(", ")
    }
}

/// A uniform draw in the open interval (0, 1) from the crate's SplitMix64
/// ([`crate::rng`]): `((x >> 11) + 0.5) · 2⁻⁵³`.
fn next_open01(rng: &mut SplitMix64) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// A style code of length `dim` drawn from N(0, I), reproducibly from `seed`.
///
/// The exact generator, so that other implementations can reproduce it:
///
/// * SplitMix64 with state `seed`: `state += 0x9E3779B97F4A7C15` (wrapping), then
///   `z = state; z = (z ^ z>>30)·0xBF58476D1CE4E5B9; z = (z ^ z>>27)·0x94D049BB133111EB;
///   z ^ z>>31` (wrapping u64 arithmetic);
/// * each uniform `u = ((z >> 11) + 0.5) / 2⁵³` (in (0, 1), never 0);
/// * Box–Muller in f64 on consecutive pairs `(u1, u2)`: `r = sqrt(−2 ln u1)`,
///   values `r·cos(2π u2)` then `r·sin(2π u2)`, in that order, until `dim` values (an odd
///   `dim` drops the last sine); each value is rounded to f32.
///
/// In Python:
///
/// ```text
/// M = 2**64 - 1
/// def seeded_style(seed, dim):
///     state, out = seed, []
///     def nxt():
///         nonlocal state
///         state = (state + 0x9E3779B97F4A7C15) & M
///         z = state
///         z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
///         z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
///         return (((z ^ (z >> 31)) >> 11) + 0.5) / 2**53
///     while len(out) < dim:
///         u1, u2 = nxt(), nxt()
///         r = math.sqrt(-2 * math.log(u1))
///         out += [r * math.cos(2 * math.pi * u2), r * math.sin(2 * math.pi * u2)]
///     return numpy.float32(out[:dim])
/// ```
pub fn seeded_style(seed: u64, dim: usize) -> Vec<f32> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::with_capacity(dim + 1);
    while out.len() < dim {
        let (u1, u2) = (next_open01(&mut rng), next_open01(&mut rng));
        let r = (-2.0 * u1.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * u2;
        out.push((r * a.cos()) as f32);
        out.push((r * a.sin()) as f32);
    }
    out.truncate(dim);
    out
}

/// The code `choice` selects for `model`, whose style input takes `style_dim` values (see the
/// module docs). Errors: [`Error::Model`] naming the model for a code of the wrong length or
/// a name that is not there (listing the names that are), and the styles file's own
/// [`Error::Io`] / [`Error::Format`].
pub fn resolve_style(choice: &StyleChoice, model: &Path, style_dim: usize) -> Result<Vec<f32>> {
    let model_err = |reason: String| Error::Model {
        path: model.to_path_buf(),
        reason,
    };
    let (code, from): (Vec<f32>, String) = match choice {
        StyleChoice::Seed(seed) => (seeded_style(*seed, style_dim), format!("seed {seed}")),
        StyleChoice::Default => match StyleBook::beside_model(model)? {
            Some(book) => match book.default_code() {
                Some(code) => (
                    code.to_vec(),
                    format!("the default of {}", book.source.display()),
                ),
                None => (vec![0.0; style_dim], "the zero code".into()),
            },
            None => (vec![0.0; style_dim], "the zero code".into()),
        },
        StyleChoice::File(path) => {
            let book = StyleBook::load(path)?;
            match book.default_code() {
                Some(code) => (code.to_vec(), path.display().to_string()),
                None => {
                    return Err(Error::format(
                        path.display().to_string(),
                        format!(
                            "holds several codes ({}) and no default; give \"default\" or use \
                             style=NAME with the file beside the model",
                            book.names()
                        ),
                    ))
                }
            }
        }
        StyleChoice::Named(name) => {
            let book = StyleBook::beside_model(model)?.ok_or_else(|| {
                model_err(format!(
                    "style '{name}' asked for, but there is no styles file beside the model \
                     (<stem>.styles.json or styles.json)"
                ))
            })?;
            match book.get(name) {
                Some(code) => (
                    code.to_vec(),
                    format!("'{name}' in {}", book.source.display()),
                ),
                None => {
                    return Err(model_err(format!(
                        "no style '{name}' in {} (it has: {})",
                        book.source.display(),
                        book.names()
                    )))
                }
            }
        }
    };
    if code.len() != style_dim {
        return Err(model_err(format!(
            "style code from {from} has {} values; the model's style input takes {style_dim}",
            code.len()
        )));
    }
    Ok(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_codes_are_deterministic_and_roughly_standard_normal() {
        assert_eq!(seeded_style(3, 8), seeded_style(3, 8));
        assert_ne!(seeded_style(3, 8), seeded_style(4, 8));
        assert_eq!(seeded_style(3, 7)[..], seeded_style(3, 8)[..7]);
        let v = seeded_style(12345, 100_000);
        let n = v.len() as f64;
        let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let var = v
            .iter()
            .map(|&x| (f64::from(x) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        assert!(v.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn styles_files_parse_and_validate() {
        let book = StyleBook::parse(
            r#"{"style_dim": 2, "codes": {"a": [1, 2], "b": [3, 4]}, "default": "b"}"#,
            "s.json",
        )
        .unwrap();
        assert_eq!(book.default_code(), Some(&[3.0f32, 4.0][..]));
        assert_eq!(book.get("a"), Some(&[1.0f32, 2.0][..]));
        let single = StyleBook::parse(r#"{"code": [0.5, -0.5, 1]}"#, "c.json").unwrap();
        assert_eq!(single.style_dim, 3);
        assert_eq!(single.default_code(), Some(&[0.5f32, -0.5, 1.0][..]));
        let no_default = StyleBook::parse(r#"{"codes": {"a": [1], "b": [2]}}"#, "n.json").unwrap();
        assert_eq!(no_default.default_code(), None);
        for bad in [
            "nope",
            "[]",
            "{}",
            r#"{"codes": {"a": [1, 2], "b": [3]}}"#,
            r#"{"style_dim": 3, "codes": {"a": [1, 2]}}"#,
            r#"{"code": [1, "x"]}"#,
            r#"{"codes": {"a": [1]}, "default": "zzz"}"#,
            r#"{"style_dim": 0, "code": []}"#,
        ] {
            let e = StyleBook::parse(bad, "bad.json").unwrap_err();
            assert!(matches!(e, Error::Format { .. }), "{bad}: {e:?}");
            assert!(e.to_string().contains("bad.json"), "{e}");
        }
    }

    #[test]
    fn resolve_by_name_file_default_seed() {
        let t = tempfile::tempdir().unwrap();
        let model = t.path().join("gen.onnx");
        // No styles file: default is the zero code, a name is an error naming the model.
        assert_eq!(
            resolve_style(&StyleChoice::Default, &model, 3).unwrap(),
            vec![0.0; 3]
        );
        let e = resolve_style(&StyleChoice::Named("x".into()), &model, 3).unwrap_err();
        assert!(matches!(e, Error::Model { .. }) && e.to_string().contains("gen.onnx"));
        // styles.json beside the model.
        std::fs::write(
            t.path().join("styles.json"),
            r#"{"style_dim": 3, "codes": {"seed0": [1, 2, 3], "night": [4, 5, 6]}}"#,
        )
        .unwrap();
        assert_eq!(
            resolve_style(&StyleChoice::Named("night".into()), &model, 3).unwrap(),
            vec![4.0, 5.0, 6.0]
        );
        let e = resolve_style(&StyleChoice::Named("day".into()), &model, 3).unwrap_err();
        assert!(e.to_string().contains("night, seed0"), "{e}");
        assert_eq!(
            resolve_style(&StyleChoice::Default, &model, 3).unwrap(),
            vec![0.0; 3]
        );
        // <stem>.styles.json wins over styles.json.
        std::fs::write(t.path().join("gen.styles.json"), r#"{"code": [7, 8, 9]}"#).unwrap();
        assert_eq!(
            resolve_style(&StyleChoice::Default, &model, 3).unwrap(),
            vec![7.0, 8.0, 9.0]
        );
        // Wrong length is an error naming the model.
        let e = resolve_style(&StyleChoice::Default, &model, 8).unwrap_err();
        assert!(matches!(e, Error::Model { .. }), "{e:?}");
        assert!(e.to_string().contains("3 values") && e.to_string().contains("8"));
        // A file given directly.
        let f = t.path().join("mine.json");
        std::fs::write(&f, r#"{"code": [1, 1, 1]}"#).unwrap();
        assert_eq!(
            resolve_style(&StyleChoice::File(f), &model, 3).unwrap(),
            vec![1.0; 3]
        );
        let e =
            resolve_style(&StyleChoice::File(t.path().join("styles.json")), &model, 3).unwrap_err();
        assert!(e.to_string().contains("no default"), "{e}");
        assert_eq!(
            resolve_style(&StyleChoice::Seed(5), &model, 3).unwrap(),
            seeded_style(5, 3)
        );
    }
}
