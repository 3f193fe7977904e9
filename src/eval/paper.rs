//! The paper's published figures for the STheReO Valley split, shown beside ours in the report.
//!
//! Source: Table 1 (DBoW column, top-1 recall) and §4.2 (APCE on Valley) of "Overcoming
//! Temperature Discrepancy in Thermal Image Place Recognition using Edge-guided Multimodal
//! Image-to-Image Translation". The split: query `valley_evening`, database `valley_morning` +
//! `valley_afternoon`, one frame per 2 m (466 queries, 944 database frames). The paper gives no
//! DBoW top-5/10, no DBoW figure for the asymmetric translator and does not state the distance
//! that counts as a match.

use super::row::StudyRow;
use crate::dataset::canonical_sequence_name;
use crate::preprocess::{PreprocessSpec, Rescale};

/// The sequences the paper trains on (KAIST morning, afternoon and evening; "train on KAIST,
/// validate on Valley", `paper-method.md`): `tvpr eval`
/// trains its vocabularies on those of them the training dataset has when neither a
/// vocabulary nor training sequences are given.
pub const PAPER_TRAINING_SEQUENCES: [&str; 3] =
    ["kaist_morning", "kaist_afternoon", "kaist_evening"];

/// The paper's DBoW top-1 recall and APCE for one method.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PaperFigures {
    /// The method as the paper names it.
    pub method: &'static str,
    /// DBoW top-1 recall (Table 1).
    pub dbow_top1: Option<f64>,
    /// APCE on Valley (§4.2).
    pub apce: Option<f64>,
}

/// The paper's methods with their figures.
pub const PAPER_FIGURES: [PaperFigures; 5] = [
    PaperFigures {
        method: "min-max",
        dbow_top1: Some(0.26),
        apce: None,
    },
    PaperFigures {
        method: "CycleGAN",
        dbow_top1: Some(0.06),
        apce: Some(0.1363),
    },
    PaperFigures {
        method: "ToDayGAN",
        dbow_top1: Some(0.25),
        apce: Some(0.1000),
    },
    PaperFigures {
        method: "Ours (asymmetric)",
        dbow_top1: None,
        apce: None,
    },
    PaperFigures {
        method: "Ours (symmetric)",
        dbow_top1: Some(0.46),
        apce: Some(0.3643),
    },
];

/// True when the split is the paper's Valley one: query `valley_evening` and database
/// `valley_morning` + `valley_afternoon` (in either order; names compared through
/// [`canonical_sequence_name`], so `sthereo_07_valley_evening` counts).
pub fn is_sthereo_valley_split(query: &str, database: &[String]) -> bool {
    let mut db: Vec<String> = database
        .iter()
        .map(|d| canonical_sequence_name(d))
        .collect();
    db.sort();
    canonical_sequence_name(query) == "valley_evening"
        && db == ["valley_afternoon", "valley_morning"]
}

/// The paper's figures for a row, if the row is one of the paper's methods: plain min-max
/// (`minmax`), a translator whose model file name contains `cyclegan` or `todaygan`, or the
/// project's translator (any other translator model) in symmetric or asymmetric mode.
pub fn paper_figures_for(row: &StudyRow) -> Option<PaperFigures> {
    match &row.spec {
        PreprocessSpec::Rescale(Rescale::MinMax) => Some(PAPER_FIGURES[0]),
        PreprocessSpec::Translator { model, mode, .. } => {
            let name = model
                .file_name()
                .map(|n| n.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            if name.contains("cyclegan") {
                Some(PAPER_FIGURES[1])
            } else if name.contains("todaygan") {
                Some(PAPER_FIGURES[2])
            } else if *mode == crate::preprocess::TranslatorMode::Asymmetric {
                Some(PAPER_FIGURES[3])
            } else {
                Some(PAPER_FIGURES[4])
            }
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valley_split_detection() {
        let db = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(is_sthereo_valley_split(
            "valley_evening",
            &db(&["valley_morning", "valley_afternoon"])
        ));
        assert!(is_sthereo_valley_split(
            "sthereo_07_valley_evening",
            &db(&["sthereo_09_Valley_Afternoon", "sthereo_08_valley_morning"])
        ));
        assert!(!is_sthereo_valley_split(
            "synth_evening",
            &db(&["synth_morning", "synth_afternoon"])
        ));
        assert!(!is_sthereo_valley_split(
            "valley_evening",
            &db(&["valley_morning"])
        ));
        assert!(!is_sthereo_valley_split(
            "kaist_evening",
            &db(&["valley_morning", "valley_afternoon"])
        ));
    }

    #[test]
    fn figures_by_row() {
        let row = |s: &str| StudyRow::new(s).unwrap();
        assert_eq!(
            paper_figures_for(&row("minmax")).unwrap().dbow_top1,
            Some(0.26)
        );
        assert_eq!(paper_figures_for(&row("clahe")), None);
        assert_eq!(paper_figures_for(&row("percentile:1,99")), None);
        let t = paper_figures_for(&row("translator:m/translator.onnx")).unwrap();
        assert_eq!((t.dbow_top1, t.apce), (Some(0.46), Some(0.3643)));
        let a = paper_figures_for(&row("translator:m/translator.onnx:asymmetric")).unwrap();
        assert_eq!(a.dbow_top1, None);
        let c = paper_figures_for(&row("translator:m/cyclegan.onnx")).unwrap();
        assert_eq!((c.dbow_top1, c.apce), (Some(0.06), Some(0.1363)));
    }
}
