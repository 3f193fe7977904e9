//! `tvpr build-vocab`, `tvpr index` and `tvpr query` end to end on generated 14-bit frames:
//! every indexed frame, queried, comes back first with its own image as the label (read from
//! the database's manifest); the pipeline options recorded at index time are the ones the
//! query uses; a database without a manifest pipeline, or queried with another vocabulary, is
//! refused with a message.

use std::path::PathBuf;

use thermal_vpr::database::Database;
use thermal_vpr::pipeline::{ExtractorKind, PipelineSpec, SelectionMode};
use thermal_vpr::ThermalFrame;

#[path = "common/cli.rs"]
mod cli;

use cli::{s, textured_frame as frame, tvpr, tvpr_ok};

#[test]
fn build_vocab_index_and_query_agree() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let files: Vec<PathBuf> = (0..8)
        .map(|i| {
            let p = frames.join(format!("{i:02}.png"));
            frame(i).save_png16(&p).unwrap();
            p
        })
        .collect();
    let vocab = dir.path().join("v.tvv");
    let db = dir.path().join("db.tvdb");
    let opts = [
        "--preprocess",
        "percentile:1,99",
        "--features",
        "500",
        "--mode",
        "opencv",
    ];
    let mut args = vec![
        "build-vocab",
        "--images",
        s(&frames),
        "-k",
        "10",
        "-L",
        "3",
        "--out",
        s(&vocab),
    ];
    args.extend(opts);
    tvpr_ok(&args);
    let mut args = vec![
        "index",
        "--vocab",
        s(&vocab),
        "--images",
        s(&frames),
        "--out",
        s(&db),
    ];
    args.extend(opts);
    tvpr_ok(&args);
    // Only the database: the manifest is inside it.
    let mut written: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    written.sort();
    assert_eq!(written, ["db.tvdb", "frames", "v.tvv"]);

    let loaded = Database::load(&db, None).unwrap();
    assert_eq!(
        loaded.pipeline(),
        Some(&PipelineSpec {
            preprocess: "percentile:1,99".into(),
            extractor: ExtractorKind::Native,
            features: 500,
            selection: SelectionMode::Opencv,
        })
    );
    for (id, f) in (0u32..).zip(&files) {
        assert_eq!(loaded.label(id), Some(s(f)));
    }
    // One call for every frame: one JSON line per query, in the order given.
    let mut args = vec![
        "query",
        "--vocab",
        s(&vocab),
        "--db",
        s(&db),
        "--top",
        "2",
        "--json",
    ];
    args.extend(files.iter().map(|f| s(f)));
    let out = tvpr_ok(&args);
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), files.len());
    for ((id, f), line) in (0u32..).zip(&files).zip(&lines) {
        assert_eq!(line["query"], s(f), "{line}");
        let hits = line["results"].as_array().unwrap();
        assert_eq!(hits.len(), 2, "{line}");
        assert_eq!(hits[0]["rank"], 1);
        assert_eq!(hits[0]["entry"], id, "{f:?}: {line}");
        assert_eq!(hits[0]["image"], s(f));
    }
    // The answers are the library's, to the last bit of every score.
    let v = std::sync::Arc::new(thermal_vpr::Vocabulary::load_any(&vocab).unwrap());
    let spec = loaded.pipeline().unwrap().clone();
    let pipeline = spec
        .build(&[], &thermal_vpr::preprocess::TranslatorOptions::default())
        .unwrap()
        .with_vocabulary(v);
    for (f, line) in files.iter().zip(&lines) {
        let frame = ThermalFrame::load(f).unwrap();
        let want = pipeline.query(&loaded, &frame, 2).unwrap();
        let hits = line["results"].as_array().unwrap();
        for (w, h) in want.iter().zip(hits) {
            assert_eq!(h["entry"], w.entry);
            assert_eq!(h["common_words"], w.common_words);
            assert_eq!(h["score"].as_f64().unwrap().to_bits(), w.score.to_bits());
        }
    }
    // The folder as the query, CSV: a header and one row per image (sorted, as listed).
    let out = tvpr_ok(&[
        "query",
        "--vocab",
        s(&vocab),
        "--db",
        s(&db),
        "--top",
        "3",
        "--csv",
        s(&frames),
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0][..6],
        ["query", "features", "words", "entry_1", "image_1", "score_1"]
    );
    assert_eq!(rows[0].len(), 3 + 3 * 3);
    assert_eq!(rows.len(), 1 + files.len());
    for ((id, f), row) in (0u32..).zip(&files).zip(&rows[1..]) {
        assert_eq!(row[0], s(f));
        assert_eq!(row[3], id.to_string());
        assert_eq!(row[4], s(f));
        let score: f64 = row[5].parse().unwrap();
        assert!(score > 0.0 && score <= 1.0, "{score}");
    }
    // A file that cannot be read: reported, naming it; the others are still answered.
    let missing = dir.path().join("missing.png");
    let out = tvpr(&[
        "query",
        "--vocab",
        s(&vocab),
        "--db",
        s(&db),
        s(&files[0]),
        s(&missing),
        s(&files[1]),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(s(&missing)), "{stderr}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let answered: Vec<&str> = stdout.lines().collect();
    assert_eq!(answered.len(), 2, "{stdout}");
    assert!(answered[0].starts_with(s(&files[0])) && answered[0].contains("#0 "));
    assert!(answered[1].starts_with(s(&files[1])) && answered[1].contains("#1 "));

    // Another vocabulary: refused, naming the fingerprints.
    let other = dir.path().join("other.tvv");
    tvpr_ok(&[
        "build-vocab",
        "--images",
        s(&files[0]),
        s(&files[1]),
        "-k",
        "5",
        "-L",
        "2",
        "--out",
        s(&other),
    ]);
    let out = tvpr(&["query", "--vocab", s(&other), "--db", s(&db), s(&files[0])]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("fingerprint mismatch"));

    // A database without a recorded pipeline (made by the library, not by `tvpr index`).
    let bare = dir.path().join("bare.tvdb");
    let v = thermal_vpr::Vocabulary::load_any(&vocab).unwrap();
    Database::for_vocabulary(&v, thermal_vpr::DirectIndex::None)
        .unwrap()
        .save(&bare, v.fingerprint())
        .unwrap();
    let out = tvpr(&[
        "query",
        "--vocab",
        s(&vocab),
        "--db",
        s(&bare),
        s(&files[0]),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("records no pipeline"));
}
