//! `tvpr build-vocab`, `tvpr index` and `tvpr query` end to end on generated 14-bit frames:
//! every indexed frame, queried, comes back first with its own image as the label (read from
//! the database's manifest); the pipeline options recorded at index time are the ones the
//! query uses; a database without a manifest pipeline, or queried with another vocabulary, is
//! refused with a message.

use std::path::{Path, PathBuf};
use std::process::Command;

use thermal_vpr::database::Database;
use thermal_vpr::pipeline::{ExtractorKind, PipelineSpec, SelectionMode};
use thermal_vpr::ThermalFrame;

/// 4×4-pixel blocks of hashed intensity, another pattern per `seed` (plenty of corners).
fn frame(seed: u64) -> ThermalFrame {
    let (w, h) = (160u32, 128u32);
    let counts = (0..w * h)
        .map(|i| {
            let z = (((i % w) / 4) as u64) | (((i / w) / 4) as u64) << 16 | seed << 32;
            let z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            let z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            (3000 + (z >> 52) % 2000) as u16
        })
        .collect();
    ThermalFrame::new(w, h, 14, counts).unwrap()
}

fn tvpr(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tvpr"))
        .args(args)
        .output()
        .expect("run tvpr")
}

/// `tvpr args`, which must succeed (its standard error is the failure message).
fn tvpr_ok(args: &[&str]) -> std::process::Output {
    let out = tvpr(args);
    assert!(
        out.status.success(),
        "tvpr {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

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
        let out = tvpr_ok(&[
            "query",
            "--vocab",
            s(&vocab),
            "--db",
            s(&db),
            s(f),
            "--top",
            "2",
            "--json",
        ]);
        let hits: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(hits[0]["entry"], id, "{f:?}: {hits}");
        assert_eq!(hits[0]["image"], s(f));
    }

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
