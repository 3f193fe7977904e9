//! The study's report as Markdown, laid out like the paper's Table 1: one row per
//! preprocessing method; columns top-1 / top-5 / top-10 recall and the area under the
//! precision–recall curve at the main radius, APCE for translator rows and, on the paper's
//! STheReO Valley split, the paper's DBoW top-1 and APCE beside ours. A second table gives the
//! other radii; then the settings, per-row details and timings.

use std::fmt::Write;

use super::result::{RowResult, StudyResult, VocabularyOrigin};

fn num(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "–".into(),
    }
}

/// Recall at each N of the study, then AUC, at radius index `ri`.
fn radius_cells(row: &RowResult, ri: usize, top_n: &[usize]) -> Vec<String> {
    let r = &row.radii[ri];
    let mut cells: Vec<String> = top_n.iter().map(|&n| num(r.recall.at(n), 3)).collect();
    cells.push(num(Some(r.pr.auc), 3));
    cells
}

fn table_row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

/// The main table (Table 1 layout) at the first radius, as Markdown.
pub fn render_table(result: &StudyResult) -> String {
    let s = &result.settings;
    let paper = s.sthereo_valley;
    let any_apce = result.rows.iter().any(|r| r.apce.is_some());
    let mut header = vec!["Preprocessing".to_string()];
    header.extend(s.top_n.iter().map(|n| format!("top-{n}")));
    header.push("PR AUC".into());
    if any_apce || paper {
        header.push("APCE".into());
    }
    if paper {
        header.push("paper DBoW top-1".into());
        header.push("paper APCE".into());
    }
    let mut out = table_row(&header);
    out.push_str(&table_row(&vec!["---".to_string(); header.len()]));
    for row in &result.rows {
        let mut cells = vec![row.label.clone()];
        cells.extend(radius_cells(row, 0, &s.top_n));
        if any_apce || paper {
            cells.push(num(row.apce.as_ref().map(|a| a.value), 4));
        }
        if paper {
            cells.push(num(row.paper.and_then(|p| p.dbow_top1), 2));
            cells.push(num(row.paper.and_then(|p| p.apce), 4));
        }
        out.push_str(&table_row(&cells));
    }
    out
}

/// The table of the radii after the first (empty if there is only one).
fn render_other_radii(result: &StudyResult) -> String {
    let s = &result.settings;
    if s.radii_m.len() < 2 {
        return String::new();
    }
    let mut header = vec!["Preprocessing".to_string()];
    for r in &s.radii_m[1..] {
        header.extend(s.top_n.iter().map(|n| format!("{r} m top-{n}")));
        header.push(format!("{r} m AUC"));
    }
    let mut out = table_row(&header);
    out.push_str(&table_row(&vec!["---".to_string(); header.len()]));
    for row in &result.rows {
        let mut cells = vec![row.label.clone()];
        for ri in 1..s.radii_m.len() {
            cells.extend(radius_cells(row, ri, &s.top_n));
        }
        out.push_str(&table_row(&cells));
    }
    out
}

fn origin(o: VocabularyOrigin) -> &'static str {
    match o {
        VocabularyOrigin::File => "file",
        VocabularyOrigin::Given => "given",
        VocabularyOrigin::Trained => "trained",
        VocabularyOrigin::Cached => "cached",
    }
}

/// The whole `report.md`.
pub fn render_report(result: &StudyResult) -> String {
    let s = &result.settings;
    let c = &result.counts;
    let main = s.radii_m.first().copied().unwrap_or(f64::NAN);
    let mut out = String::new();
    let _ = writeln!(out, "# Place recognition with DBoW: `{}`\n", s.query);
    let _ = writeln!(
        out,
        "Query `{}` ({} frames) against the database `{}` ({} frames), one frame per {} m \
         of travel. A query is correct at top-N when one of its N best database frames by \
         BoW score lies within {} m of it; recall is over **all** queries ({} of them have \
         no database frame within {} m). No temporal or geometric check. The PR curve sweeps \
         a threshold over each query's top-1 score (the paper's Fig. 4); `pr.png` plots it.\n",
        s.query,
        c.queries,
        s.database.join("` + `"),
        c.database,
        s.sample_m,
        main,
        c.queries_without_positives.first().copied().unwrap_or(0),
        main
    );
    let _ = writeln!(out, "## Table 1 (DBoW, {main} m)\n");
    out.push_str(&render_table(result));
    if s.sthereo_valley {
        out.push_str(
            "\nThe paper's figures: Table 1's DBoW column (top-1 only; none for the \
             asymmetric translator) and §4.2's APCE on Valley. The paper does not state its \
             match radius.\n",
        );
    }
    let other = render_other_radii(result);
    if !other.is_empty() {
        let _ = writeln!(out, "\n## Other radii\n");
        out.push_str(&other);
    }

    let _ = writeln!(out, "\n## Settings\n");
    let _ = writeln!(out, "- dataset: `{}`", s.dataset.display());
    let _ = writeln!(
        out,
        "- query: `{}`, {} frames ({} before sampling)",
        s.query, c.queries, c.query_frames_before_sampling
    );
    let _ = writeln!(
        out,
        "- database: `{}`, {} frames ({} before sampling)",
        s.database.join("` + `"),
        c.database,
        c.database_frames_before_sampling
    );
    if s.sample_m > 0.0 {
        let _ = writeln!(
            out,
            "- sampling: one frame per {} m ({})",
            s.sample_m, s.sampling_rule
        );
    } else {
        let _ = writeln!(out, "- sampling: none (every frame kept)");
    }
    let radii: Vec<String> = s
        .radii_m
        .iter()
        .zip(&c.queries_without_positives)
        .map(|(r, w)| format!("{r} m ({w} queries without a positive)"))
        .collect();
    let _ = writeln!(out, "- positive radii: {}", radii.join(", "));
    let _ = writeln!(out, "- extractor: {}", s.extractor);
    let _ = writeln!(out, "- vocabulary: {}", s.vocabulary);
    if let Some(t) = &s.training {
        if let Some(dir) = &t.cache_dir {
            let _ = writeln!(out, "- vocabulary cache: `{}`", dir.display());
        }
    }
    let _ = writeln!(out, "- threads: {}", s.threads);
    let _ = writeln!(
        out,
        "- time: {:.1} s in all ({:.1} s decoding frames)",
        result.timings.total_s, result.timings.load_frames_s
    );

    let _ = writeln!(out, "\n## Rows\n");
    out.push_str(&table_row(
        &[
            "Preprocessing",
            "spec",
            "query side",
            "database side",
            "vocabulary",
            "features/frame (query, db)",
            "queries without results",
        ]
        .map(String::from),
    ));
    out.push_str(&table_row(&vec!["---".to_string(); 7]));
    for r in &result.rows {
        let v = &r.vocabulary;
        out.push_str(&table_row(&[
            r.label.clone(),
            format!("`{}`", r.spec),
            r.query_preprocessor.clone(),
            r.database_preprocessor.clone(),
            format!(
                "{} k{}L{}, {} words, {}",
                origin(v.origin),
                v.k,
                v.depth,
                v.words,
                v.fingerprint
            ),
            format!(
                "{:.0}, {:.0}",
                r.features.mean_query, r.features.mean_database
            ),
            r.features.queries_without_results.to_string(),
        ]));
    }

    let _ = writeln!(out, "\n## Times (seconds)\n");
    out.push_str(&table_row(
        &[
            "Preprocessing",
            "setup",
            "vocabulary",
            "features (wall)",
            "preprocess (thread)",
            "extract (thread)",
            "index",
            "query",
            "APCE",
            "total",
        ]
        .map(String::from),
    ));
    out.push_str(&table_row(&vec!["---".to_string(); 10]));
    for r in &result.rows {
        let t = &r.timings;
        out.push_str(&table_row(&[
            r.label.clone(),
            format!("{:.2}", t.setup_s),
            format!("{:.2}", t.vocabulary_s),
            format!("{:.2}", t.features_s),
            format!("{:.2}", t.preprocess_thread_s),
            format!("{:.2}", t.extract_thread_s),
            format!("{:.3}", t.index_s),
            format!("{:.3}", t.query_s),
            format!("{:.2}", t.apce_s),
            format!("{:.2}", t.total_s),
        ]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::paper::{is_sthereo_valley_split, paper_figures_for};
    use crate::eval::pr::pr_curve;
    use crate::eval::recall::recall_at_n;
    use crate::eval::result::*;
    use crate::eval::row::StudyRow;

    /// A two-row result over a hand-made split of 4 queries, built the way a study builds it.
    fn result(query: &str, database: &[&str]) -> StudyResult {
        let database: Vec<String> = database.iter().map(|s| s.to_string()).collect();
        let valley = is_sthereo_valley_split(query, &database);
        let ranked = vec![vec![0, 1], vec![2, 0], vec![1, 2], vec![]];
        let positives = vec![vec![0], vec![0], vec![1, 2], vec![]];
        let rows = ["minmax", "clahe"]
            .iter()
            .map(|spec| {
                let row = StudyRow::new(spec).unwrap();
                RowResult {
                    label: row.label.clone(),
                    spec: row.spec_text.clone(),
                    query_preprocessor: row.label.clone(),
                    database_preprocessor: row.label.clone(),
                    radii: vec![RadiusResult {
                        radius_m: 25.0,
                        recall: recall_at_n(&ranked, &positives, &[1, 5, 10]),
                        pr: pr_curve(&[(0.9, true), (0.5, false), (0.4, true)], 3, true),
                    }],
                    apce: None,
                    paper: valley.then(|| paper_figures_for(&row)).flatten(),
                    vocabulary: VocabularyInfo {
                        origin: VocabularyOrigin::Trained,
                        path: None,
                        k: 10,
                        depth: 5,
                        words: 100,
                        fingerprint: "0".into(),
                        training_frames: Some(3),
                        training_descriptors: Some(30),
                    },
                    features: FeatureCounts {
                        mean_query: 10.0,
                        mean_database: 10.0,
                        queries_without_features: 0,
                        database_without_features: 0,
                        queries_without_results: 1,
                    },
                    timings: RowTimings::default(),
                    higher_is_better: true,
                    retrievals: vec![],
                    pictures: None,
                }
            })
            .collect();
        StudyResult {
            settings: StudySettings {
                dataset: "/data".into(),
                query: query.into(),
                database,
                sthereo_valley: valley,
                sample_m: 2.0,
                sampling_rule: "NearestKept".into(),
                radii_m: vec![25.0],
                top_n: vec![1, 5, 10],
                extractor: "orb".into(),
                vocabulary: "trained".into(),
                training: None,
                threads: 2,
            },
            counts: StudyCounts {
                queries: 4,
                database: 3,
                queries_without_positives: vec![1],
                query_frames_before_sampling: 4,
                database_frames_before_sampling: 3,
            },
            timings: StudyTimings::default(),
            rows,
            queries: vec![],
            database: vec![],
        }
    }

    #[test]
    fn paper_column_only_for_the_sthereo_valley_split() {
        let valley = render_report(&result(
            "sthereo_07_valley_evening",
            &["valley_morning", "valley_afternoon"],
        ));
        assert!(
            valley.contains("| paper DBoW top-1 | paper APCE |"),
            "{valley}"
        );
        // Ours (recall@1 = 2/4, @5 = @10 = 3/4; AUC of the curve (1, 1/3), (1/2, 1/3),
        // (2/3, 2/3) from (1, 0): 1/3 + 1/3·(1/2 + 2/3)/2 = 0.528) beside the paper's 0.26.
        assert!(
            valley.contains("| minmax | 0.500 | 0.750 | 0.750 | 0.528 | – | 0.26 | – |"),
            "{valley}"
        );
        assert!(valley.contains("| clahe | 0.500 | 0.750 | 0.750 | 0.528 | – | – | – |"));

        for (q, db) in [
            ("synth_evening", ["synth_morning", "synth_afternoon"]),
            ("kaist_evening", ["kaist_morning", "kaist_afternoon"]),
            ("valley_evening", ["valley_morning", "kaist_afternoon"]),
        ] {
            let other = render_report(&result(q, &db));
            assert!(!other.contains("paper DBoW"), "{other}");
            assert!(other.contains("| Preprocessing | top-1 | top-5 | top-10 | PR AUC |\n"));
            assert!(other.contains("| minmax | 0.500 | 0.750 | 0.750 | 0.528 |\n"));
        }
    }
}
