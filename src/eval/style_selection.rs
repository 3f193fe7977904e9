//! Style selection for MUNIT-type translators (`tvpr select-style`).
//!
//! A MUNIT decoder renders a frame in the look its style code `s ∈ R^D` selects, and the
//! paper's Table 2 shows that the choice matters: on STheReO Valley, five random codes gave
//! NetVLAD top-1 recall from 0.61 to 0.81. The paper picks among them on the test split and
//! leaves an automatic choice open. This module makes the choice on a *validation* split the
//! caller provides (a query and database sequence pair that is not the test split, as the
//! paper's protocol validates on Valley after training on KAIST):
//!
//! 1. draw `candidates` codes from the prior N(0, I) with [`seeded_style`] and the seeds
//!    `seed, seed + 1, …` (reproducible, reachable later as `style=SEED`);
//! 2. run one [`Study`](super::Study) with one translator row per code (the chosen mode,
//!    symmetric or asymmetric) plus a min-max AGC row for reference, on the validation
//!    split, with the vocabulary, extractor and sampling the caller configured;
//! 3. score each code by its top-1 recall at the study's first radius
//!    ([`StyleCriterion::Recall`]; ties broken by the area under the precision–recall curve,
//!    then APCE), or by the APCE of its query translations against their min-max originals
//!    ([`StyleCriterion::Apce`], the paper's edge-consistency measure; ties broken by top-1
//!    recall); remaining ties keep the earlier seed;
//! 4. keep the best: [`StyleSelection::write_styles_file`] adds it as the code `selected`
//!    (with the whole ranking under `"selection"`) to the styles file beside the model and
//!    makes it the file's default, so that `translator:MODEL` rows in `tvpr eval` and
//!    `tvpr demo` use it without further options (`style=selected` names it explicitly).

use std::path::{Path, PathBuf};

use super::result::StudyResult;
use super::row::StudyRow;
use super::study::StudyBuilder;
use crate::error::{Error, Result};
use crate::preprocess::translator::{seeded_style, StyleBook, Translator};
use crate::preprocess::{PreprocessSpec, StyleChoice, TranslatorMode, TranslatorOptions};
use crate::progress::Progress;

/// The name the selected code is stored under in the styles file.
pub const SELECTED_STYLE: &str = "selected";

/// The label of the reference min-max row of a selection study.
const BASELINE_LABEL: &str = "minmax";

/// What a style code is scored by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StyleCriterion {
    /// Top-1 recall at the first radius on the validation split.
    #[default]
    Recall,
    /// APCE of the translated validation queries against their min-max originals.
    Apce,
}

/// The search: how many codes, from which seed, scored how, for which mode.
#[derive(Clone, Debug, PartialEq)]
pub struct StyleSearch {
    /// Number of candidate codes (≥ 1).
    pub candidates: usize,
    /// Seed of the first candidate; candidate `i` uses `seed + i`.
    pub seed: u64,
    /// The score.
    pub criterion: StyleCriterion,
    /// The translator mode the codes are tried in.
    pub mode: TranslatorMode,
}

impl Default for StyleSearch {
    /// 16 candidates from seed 0, by recall, symmetric.
    fn default() -> Self {
        Self {
            candidates: 16,
            seed: 0,
            criterion: StyleCriterion::Recall,
            mode: TranslatorMode::Symmetric,
        }
    }
}

/// One scored candidate.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StyleCandidate {
    /// Its seed ([`seeded_style`]`(seed, D)` is the code).
    pub seed: u64,
    /// The code.
    pub code: Vec<f32>,
    /// Top-1 recall at the first radius.
    pub top1: f64,
    /// Area under the precision–recall curve at the first radius.
    pub auc: f64,
    /// APCE of the query translations.
    pub apce: Option<f64>,
}

impl StyleCandidate {
    /// The sort key under `criterion`, larger is better (NaN ranks last).
    fn key(&self, criterion: StyleCriterion) -> [f64; 3] {
        let apce = self.apce.unwrap_or(f64::NEG_INFINITY);
        let k = match criterion {
            StyleCriterion::Recall => [self.top1, self.auc, apce],
            StyleCriterion::Apce => [apce, self.top1, self.auc],
        };
        k.map(|v| if v.is_nan() { f64::NEG_INFINITY } else { v })
    }
}

/// The outcome of a search.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StyleSelection {
    /// The model.
    pub model: PathBuf,
    /// The score used.
    pub criterion: StyleCriterion,
    /// The mode the codes were tried in.
    pub mode: TranslatorMode,
    /// The validation query sequence.
    pub query: String,
    /// The validation database sequences.
    pub database: Vec<String>,
    /// Validation queries and database frames.
    pub queries: usize,
    /// Database frames.
    pub database_frames: usize,
    /// The radius top-1 recall was taken at, metres.
    pub radius_m: f64,
    /// Top-1 recall of min-max AGC on the same split.
    pub minmax_top1: f64,
    /// Every candidate, in seed order.
    pub candidates: Vec<StyleCandidate>,
    /// Index of the best candidate.
    pub best: usize,
    /// Wall time of the search, seconds.
    pub seconds: f64,
}

impl StyleSelection {
    /// The best candidate.
    pub fn best(&self) -> &StyleCandidate {
        &self.candidates[self.best]
    }

    /// The styles file the selection goes to by default: the one beside the model that
    /// [`StyleBook::beside_model`] reads (the first of [`StyleBook::paths_beside`] that
    /// exists), or a new `<stem>.styles.json`.
    pub fn default_styles_path(&self) -> PathBuf {
        let paths = StyleBook::paths_beside(&self.model);
        let existing = paths.iter().find(|p| p.is_file()).cloned();
        existing.unwrap_or_else(|| paths[0].clone())
    }

    /// Adds the best code to the styles file `path` (created if missing; its other codes and
    /// fields are kept) as [`SELECTED_STYLE`], makes it the default, and records the whole
    /// selection under `"selection"`. Written atomically; the result is checked to read back
    /// as a valid styles file. Errors: [`Error::Format`] naming the file if it exists but is
    /// not a JSON object, and I/O errors.
    pub fn write_styles_file(&self, path: &Path) -> Result<()> {
        let mut doc = if path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| Error::format(path.display().to_string(), format!("not JSON: {e}")))?;
            if !v.is_object() {
                return Err(Error::format(
                    path.display().to_string(),
                    "expected a JSON object",
                ));
            }
            v
        } else {
            serde_json::json!({})
        };
        let obj = doc.as_object_mut().expect("checked to be an object");
        let best = self.best();
        obj.insert("style_dim".into(), best.code.len().into());
        let codes = obj.entry("codes").or_insert_with(|| serde_json::json!({}));
        if !codes.is_object() {
            return Err(Error::format(
                path.display().to_string(),
                "codes: expected an object of name: [numbers]",
            ));
        }
        codes
            .as_object_mut()
            .expect("checked to be an object")
            .insert(SELECTED_STYLE.into(), serde_json::json!(best.code));
        obj.insert("default".into(), SELECTED_STYLE.into());
        obj.insert(
            "selection".into(),
            serde_json::to_value(self).expect("serialisable"),
        );
        let text = serde_json::to_string_pretty(&doc).expect("serialisable") + "\n";
        // Never write a file the translator could not read back.
        StyleBook::parse(&text, path)?;
        crate::atomic::write_bytes_atomic(path, text.as_bytes())
    }

    /// A plain-text table of the candidates, best marked.
    pub fn render(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} {:?} style codes of {} on {} → {} ({} queries, {} database frames), top-1 within {} m, by {:?}:",
            self.candidates.len(),
            self.mode,
            self.model.display(),
            self.query,
            self.database.join("+"),
            self.queries,
            self.database_frames,
            self.radius_m,
            self.criterion
        );
        let _ = writeln!(
            out,
            "  {:>6}  {:>6}  {:>6}  {:>6}",
            "seed", "top-1", "AUC", "APCE"
        );
        for (i, c) in self.candidates.iter().enumerate() {
            let apce = c.apce.map_or("-".to_string(), |a| format!("{a:.4}"));
            let mark = if i == self.best { "  ← selected" } else { "" };
            let _ = writeln!(
                out,
                "  {:>6}  {:>6.3}  {:>6.3}  {:>6}{mark}",
                c.seed, c.top1, c.auc, apce
            );
        }
        let _ = writeln!(
            out,
            "  min-max AGC top-1 on the same split: {:.3}",
            self.minmax_top1
        );
        out
    }
}

/// Runs the search (see the module docs) for the MUNIT-type `model` on the validation split
/// `study` describes: its dataset, query and database sequences, vocabulary, extractor,
/// sampling and radii (its rows, translator options and APCE setting are replaced, and recall
/// is computed at N = 1 only).
///
/// Errors: [`Error::InvalidParameter`] for zero candidates; [`Error::Model`] naming the model
/// when it has no style input (a CycleGAN-type generator has nothing to select) or cannot be
/// loaded; whatever building or running the study gives.
pub fn select_style(
    model: &Path,
    study: StudyBuilder,
    search: &StyleSearch,
    options: &TranslatorOptions,
    progress: &dyn Progress,
) -> Result<StyleSelection> {
    let start = std::time::Instant::now();
    if search.candidates == 0 {
        return Err(Error::param("candidates", "must be at least 1"));
    }
    let translator = Translator::load(model, &StyleChoice::Default, options)?;
    let dim = translator.info().style_dim().ok_or_else(|| Error::Model {
        path: model.to_path_buf(),
        reason: "has no style input (a CycleGAN-type generator): there is no style to select"
            .into(),
    })?;
    drop(translator);
    let seeds: Vec<u64> = (0..search.candidates as u64)
        .map(|i| search.seed.wrapping_add(i))
        .collect();
    let mode_name = match search.mode {
        TranslatorMode::Symmetric => "symmetric",
        TranslatorMode::Asymmetric => "asymmetric",
    };
    let mut rows = vec![StudyRow::labelled(BASELINE_LABEL, "minmax")?];
    for &seed in &seeds {
        rows.push(StudyRow {
            label: format!("style-seed{seed}"),
            spec_text: format!("translator:{}:{mode_name}:style={seed}", model.display()),
            spec: PreprocessSpec::Translator {
                model: model.to_path_buf(),
                mode: search.mode,
                style: StyleChoice::Seed(seed),
            },
        });
    }
    let result = study
        .rows(rows)
        .top_n([1])
        .translator_options(options.clone())
        .apce(true)
        .pictures(false)
        .build()?
        .run(progress)?;
    Ok(selection_from(model, search, dim, &seeds, &result, start))
}

/// Scores the rows of a finished selection study.
fn selection_from(
    model: &Path,
    search: &StyleSearch,
    dim: usize,
    seeds: &[u64],
    result: &StudyResult,
    start: std::time::Instant,
) -> StyleSelection {
    let first = |row: &super::result::RowResult| -> (f64, f64) {
        row.radii.first().map_or((f64::NAN, f64::NAN), |r| {
            (r.recall.at(1).unwrap_or(f64::NAN), r.pr.auc)
        })
    };
    let minmax_top1 = result.row(BASELINE_LABEL).map_or(f64::NAN, |r| first(r).0);
    let candidates: Vec<StyleCandidate> = seeds
        .iter()
        .map(|&seed| {
            let row = result
                .row(&format!("style-seed{seed}"))
                .expect("the study has a row per candidate");
            let (top1, auc) = first(row);
            StyleCandidate {
                seed,
                code: seeded_style(seed, dim),
                top1,
                auc,
                apce: row.apce.as_ref().map(|a| a.value),
            }
        })
        .collect();
    let best = best_index(&candidates, search.criterion);
    StyleSelection {
        model: model.to_path_buf(),
        criterion: search.criterion,
        mode: search.mode,
        query: result.settings.query.clone(),
        database: result.settings.database.clone(),
        queries: result.counts.queries,
        database_frames: result.counts.database,
        radius_m: result.settings.radii_m.first().copied().unwrap_or(f64::NAN),
        minmax_top1,
        candidates,
        best,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// The index of the best candidate: the largest key, the earliest among equals.
fn best_index(candidates: &[StyleCandidate], criterion: StyleCriterion) -> usize {
    let mut best = 0;
    for (i, c) in candidates.iter().enumerate().skip(1) {
        let (a, b) = (c.key(criterion), candidates[best].key(criterion));
        if a.partial_cmp(&b) == Some(std::cmp::Ordering::Greater) {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(seed: u64, top1: f64, auc: f64, apce: Option<f64>) -> StyleCandidate {
        StyleCandidate {
            seed,
            code: seeded_style(seed, 8),
            top1,
            auc,
            apce,
        }
    }

    #[test]
    fn recall_ranks_by_top1_then_auc_then_apce_and_keeps_the_earlier_seed() {
        let c = [
            cand(0, 0.5, 0.4, Some(0.3)),
            cand(1, 0.6, 0.3, Some(0.1)),
            cand(2, 0.6, 0.5, Some(0.1)),
            cand(3, 0.6, 0.5, Some(0.1)),
            cand(4, f64::NAN, 0.9, Some(0.9)),
        ];
        assert_eq!(best_index(&c, StyleCriterion::Recall), 2);
        assert_eq!(best_index(&c, StyleCriterion::Apce), 4);
        assert_eq!(best_index(&c[..4], StyleCriterion::Apce), 0);
    }

    fn selection(model: &Path) -> StyleSelection {
        StyleSelection {
            model: model.to_path_buf(),
            criterion: StyleCriterion::Recall,
            mode: TranslatorMode::Symmetric,
            query: "q".into(),
            database: vec!["d".into()],
            queries: 3,
            database_frames: 4,
            radius_m: 25.0,
            minmax_top1: 0.5,
            candidates: vec![cand(7, 0.4, 0.3, None), cand(8, 0.7, 0.6, Some(0.2))],
            best: 1,
            seconds: 1.0,
        }
    }

    #[test]
    fn the_selected_code_becomes_the_default_beside_the_model_and_other_codes_stay() {
        use crate::preprocess::translator::{resolve_style, StyleBook};
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("gen.onnx");
        std::fs::write(
            dir.path().join("styles.json"),
            r#"{"style_dim": 8, "codes": {"seed0": [1,2,3,4,5,6,7,8]}, "note": "kept"}"#,
        )
        .unwrap();
        let s = selection(&model);
        let path = s.default_styles_path();
        assert_eq!(path, dir.path().join("styles.json"));
        s.write_styles_file(&path).unwrap();
        let book = StyleBook::load(&path).unwrap();
        assert_eq!(book.default.as_deref(), Some(SELECTED_STYLE));
        assert_eq!(book.get("seed0").unwrap()[0], 1.0);
        assert_eq!(book.get(SELECTED_STYLE).unwrap(), seeded_style(8, 8));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"note\": \"kept\""), "{text}");
        assert!(text.contains("\"selection\""), "{text}");
        // The translator's default is now the selected code.
        let code = resolve_style(&StyleChoice::Default, &model, 8).unwrap();
        assert_eq!(code, seeded_style(8, 8));
    }

    #[test]
    fn a_new_styles_file_is_named_after_the_model_and_a_bad_one_is_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("gen.onnx");
        let s = selection(&model);
        let path = s.default_styles_path();
        assert_eq!(path, dir.path().join("gen.styles.json"));
        s.write_styles_file(&path).unwrap();
        assert!(crate::preprocess::translator::StyleBook::load(&path).is_ok());
        std::fs::write(&path, "[1, 2]").unwrap();
        let e = s.write_styles_file(&path).unwrap_err();
        assert!(e.to_string().contains("gen.styles.json"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "[1, 2]");
    }

    #[test]
    fn render_marks_the_selected_code() {
        let text = selection(Path::new("m/gen.onnx")).render();
        assert!(text.contains("← selected"), "{text}");
        assert!(text
            .lines()
            .any(|l| l.contains("0.700") && l.contains("selected")));
    }
}
