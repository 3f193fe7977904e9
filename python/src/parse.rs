//! The library's enums from the strings the CLI takes (`--weighting tf-idf`, `--scoring l1`,
//! `--mode orbslam`, ...), and back.

use pyo3::prelude::*;
use thermal_vpr::preprocess::Role;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::vocabulary::WeightingType;

use crate::errors::invalid;

/// `"query"` or `"database"`.
pub fn role(s: &str) -> PyResult<Role> {
    match s {
        "query" => Ok(Role::Query),
        "database" | "db" => Ok(Role::Database),
        _ => Err(invalid(
            "role",
            format!("{s:?}: expected \"query\" or \"database\""),
        )),
    }
}

/// `tf-idf`, `tf`, `idf` or `binary` (DBoW2's weightings).
pub fn weighting(s: &str) -> PyResult<WeightingType> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "tf-idf" | "tfidf" | "tf_idf" => WeightingType::TfIdf,
        "tf" => WeightingType::Tf,
        "idf" => WeightingType::Idf,
        "binary" => WeightingType::Binary,
        _ => {
            return Err(invalid(
                "weighting",
                format!("{s:?}: expected tf-idf, tf, idf or binary"),
            ))
        }
    })
}

/// The name [`weighting`] parses.
pub fn weighting_name(w: WeightingType) -> &'static str {
    match w {
        WeightingType::TfIdf => "tf-idf",
        WeightingType::Tf => "tf",
        WeightingType::Idf => "idf",
        WeightingType::Binary => "binary",
    }
}

/// `l1`, `l2`, `chi2`, `kl`, `bhattacharyya` or `dot` (DBoW2's scorings).
pub fn scoring(s: &str) -> PyResult<ScoringType> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "l1" => ScoringType::L1,
        "l2" => ScoringType::L2,
        "chi2" | "chi-square" | "chisquare" => ScoringType::ChiSquare,
        "kl" => ScoringType::Kl,
        "bhattacharyya" => ScoringType::Bhattacharyya,
        "dot" | "dot-product" => ScoringType::Dot,
        _ => {
            return Err(invalid(
                "scoring",
                format!("{s:?}: expected l1, l2, chi2, kl, bhattacharyya or dot"),
            ))
        }
    })
}

/// The name [`scoring`] parses.
pub fn scoring_name(s: ScoringType) -> &'static str {
    match s {
        ScoringType::L1 => "l1",
        ScoringType::L2 => "l2",
        ScoringType::ChiSquare => "chi2",
        ScoringType::Kl => "kl",
        ScoringType::Bhattacharyya => "bhattacharyya",
        ScoringType::Dot => "dot",
    }
}
