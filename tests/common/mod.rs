//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod opencv_agc;

use std::path::{Path, PathBuf};

/// The real-data folder (the one holding `thermal/`): `$THERMAL_VPR_DATA`, else
/// `../shared/data` beside the crate. Panics with a clear message when neither exists: tests
/// that call this are `#[ignore]`d and run in CI with `--include-ignored`, where `.ci/run`
/// sets the variable.
pub fn data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("THERMAL_VPR_DATA") {
        let dir = PathBuf::from(dir);
        assert!(
            dir.join("thermal").is_dir(),
            "THERMAL_VPR_DATA={} has no thermal/ folder",
            dir.display()
        );
        return dir;
    }
    let fallback = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    assert!(
        fallback.join("thermal").is_dir(),
        "real thermal data not found: set THERMAL_VPR_DATA to the folder holding thermal/ \
         (tried {})",
        fallback.display()
    );
    fallback
}

/// Every image file (PNG or TIFF) under `dir`, recursively, sorted.
pub fn image_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(
                p.extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .as_deref(),
                Some("png" | "tif" | "tiff")
            ) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The 100 real drive frames, in order.
pub fn drive_frames() -> Vec<PathBuf> {
    let files = image_files(&data_dir().join("thermal/fieldscale-drive"));
    let frames: Vec<PathBuf> = files
        .into_iter()
        .filter(|p| {
            p.file_stem()
                .and_then(|s| s.to_str())
                .is_some_and(|s| s.chars().all(|c| c.is_ascii_digit()))
        })
        .collect();
    assert_eq!(frames.len(), 100, "expected 100 numbered drive frames");
    frames
}

/// Every frame PNG that the synthetic world wrote under `dir` (one folder per sequence, the
/// STheReO layout), as (`sequence/file name`, bytes), sorted by name.
pub fn synth_pngs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for seq in std::fs::read_dir(dir).unwrap() {
        let seq = seq.unwrap().path();
        let img = seq.join("image").join("stereo_thermal_14_left");
        if !img.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&img).unwrap() {
            let f = f.unwrap().path();
            v.push((
                format!(
                    "{}/{}",
                    seq.file_name().unwrap().to_string_lossy(),
                    f.file_name().unwrap().to_string_lossy()
                ),
                std::fs::read(&f).unwrap(),
            ));
        }
    }
    v.sort();
    v
}
