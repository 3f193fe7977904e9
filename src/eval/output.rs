//! Writing a study's files into an output folder, each atomically:
//!
//! - `report.md`: [`render_report`](super::render_report);
//! - `results.json`: the whole [`StudyResult`] (serde);
//! - `pr.png`: the PR curves ([`plot`](super::plot), feature `plot`; skipped without it);
//! - `retrievals/<row>.csv`: each row's retrievals
//!   ([`render_retrievals_csv`](super::retrievals::render_retrievals_csv));
//! - `sheets/<row>-retrievals.png` and, for translator rows, `sheets/<row>-translations.png`:
//!   the picture sheets of rows that kept their pictures ([`sheets`](super::sheets), feature
//!   `plot`), linked from a "Pictures" section at the end of `report.md`.

use std::path::{Path, PathBuf};

use super::report::render_report;
use super::result::StudyResult;
use super::retrievals::render_retrievals_csv;
use super::row::label_file_stem;
use crate::atomic::write_bytes_atomic;
use crate::error::{Error, Result};

/// The files [`write_outputs`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputFiles {
    /// `report.md`.
    pub report: PathBuf,
    /// `results.json`.
    pub results: PathBuf,
    /// `pr.png` (`None` without the `plot` feature).
    pub plot: Option<PathBuf>,
    /// `retrievals/<row>.csv`, in row order.
    pub retrievals: Vec<PathBuf>,
    /// The picture sheets written, in row order.
    pub sheets: Vec<PathBuf>,
}

/// Writes the study's files into `dir` (created if missing).
pub fn write_outputs(result: &StudyResult, dir: &Path) -> Result<OutputFiles> {
    let retrieval_dir = dir.join("retrievals");
    std::fs::create_dir_all(&retrieval_dir).map_err(|e| Error::io(&retrieval_dir, e))?;
    let sheets = write_sheets(result, dir)?;
    let mut text = render_report(result);
    if !sheets.is_empty() {
        text.push_str(&pictures_section(&sheets, dir));
    }
    let report = dir.join("report.md");
    write_bytes_atomic(&report, text.as_bytes())?;
    let results = dir.join("results.json");
    let json = serde_json::to_vec_pretty(result)
        .map_err(|e| Error::param("results", format!("cannot serialise: {e}")))?;
    write_bytes_atomic(&results, &json)?;
    #[cfg(feature = "plot")]
    let plot = {
        let p = dir.join("pr.png");
        super::plot::write_pr_plot(result, &p)?;
        Some(p)
    };
    #[cfg(not(feature = "plot"))]
    let plot = None;
    let mut retrievals = Vec::new();
    for row in &result.rows {
        let p = retrieval_dir.join(format!("{}.csv", label_file_stem(&row.label)));
        write_bytes_atomic(&p, render_retrievals_csv(result, row).as_bytes())?;
        retrievals.push(p);
    }
    Ok(OutputFiles {
        report,
        results,
        plot,
        retrievals,
        sheets,
    })
}

/// The report's "Pictures" section: a link to every sheet, relative to `dir`.
fn pictures_section(sheets: &[PathBuf], dir: &Path) -> String {
    let mut s = String::from(
        "\n## Pictures\n\nRetrieval sheets: a dozen queries evenly spread over the query \
         sequence, each with its top-1 (framed green when within the main radius, red when not) \
         and the nearest true place, as the row's preprocessing gave them. Translation sheets \
         (translator rows, the paper's Fig. 5): night frame, its translation, the day frame of \
         the same place.\n\n",
    );
    for p in sheets {
        let rel = p.strip_prefix(dir).unwrap_or(p);
        let rel = rel.to_string_lossy().replace('\\', "/");
        s.push_str(&format!("- [{rel}]({rel})\n"));
    }
    s
}

/// Writes the picture sheets of every row that kept pictures into `dir/sheets/`.
#[cfg(feature = "plot")]
fn write_sheets(result: &StudyResult, dir: &Path) -> Result<Vec<PathBuf>> {
    use super::sheets::{render_retrieval_sheet, render_translation_sheet};
    let mut written = Vec::new();
    let sheet_dir = dir.join("sheets");
    for row in &result.rows {
        let Some(p) = &row.pictures else { continue };
        let stem = label_file_stem(&row.label);
        for (suffix, png) in [
            ("retrievals", render_retrieval_sheet(&row.label, p)?),
            ("translations", render_translation_sheet(&row.label, p)?),
        ] {
            let Some(png) = png else { continue };
            std::fs::create_dir_all(&sheet_dir).map_err(|e| Error::io(&sheet_dir, e))?;
            let path = sheet_dir.join(format!("{stem}-{suffix}.png"));
            write_bytes_atomic(&path, &png)?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(not(feature = "plot"))]
fn write_sheets(_: &StudyResult, _: &Path) -> Result<Vec<PathBuf>> {
    Ok(Vec::new())
}
