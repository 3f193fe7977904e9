//! Where the texture of a drive is: the scene above the horizon (trees, facades, poles; the
//! sky left out), measured the same way on real and synthetic frames, to compare the synthetic
//! canopies with the real drive frames, where trees carry much of the texture.
//!
//! ```text
//! cargo run --release --example texture_compare -- DIR [DIR ...]
//! ```
//!
//! Each DIR is a folder of raw 16-bit frames (or an STheReO sequence folder). Per folder, over
//! at most 40 frames spread evenly in file-name order:
//! - the region: rows above 230 (the horizon of a level camera with STheReO's intrinsics is at
//!   row 266), without the sky (pixels below the frame's 30th percentile of that region's
//!   range plus 25 % of it: the cold sky);
//! - its high-pass σ: the robust σ (1.4826·MAD) of each pixel minus its 5×5 mean, counts,
//!   averaged over the frames whose region is not empty;
//! - the share of ORB features (ORB-SLAM's selection, 1000 per frame, min–max frames) whose
//!   keypoints fall in the region, and their number per frame.

use std::path::{Path, PathBuf};

use thermal_vpr::features::orb::{OrbExtractor, OrbParams};
use thermal_vpr::features::Extractor;
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::ThermalFrame;

fn frames(dir: &Path) -> Vec<PathBuf> {
    let img = dir.join("image").join("stereo_thermal_14_left");
    let dir = if img.is_dir() { img } else { dir.to_path_buf() };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|it| it.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| {
        p.extension().is_some_and(|e| e == "png")
            && p.file_stem()
                .is_some_and(|s| s.to_string_lossy().chars().all(|c| c.is_ascii_digit()))
    });
    v.sort();
    let n = v.len().min(40);
    (0..n)
        .map(|i| v[(2 * i + 1) * v.len() / (2 * n)].clone())
        .collect()
}

fn robust_sigma(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let med = v[v.len() / 2];
    let mut d: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    d.sort_by(f64::total_cmp);
    1.4826 * d[d.len() / 2]
}

fn main() -> thermal_vpr::Result<()> {
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults().with_n_features(1000))?;
    println!(
        "| frames | region share | high-pass σ (counts) | ORB features in region | share of all |"
    );
    println!("|---|---:|---:|---:|---:|");
    for dir in std::env::args().skip(1).map(PathBuf::from) {
        let list = frames(&dir);
        let (mut share, mut sigma, mut feats, mut fshare) = (0.0, 0.0, 0.0, 0.0);
        let mut with_region = 0usize;
        for p in &list {
            let f = ThermalFrame::load(p)?;
            let (w, h) = (f.width() as usize, f.height() as usize);
            let c = f.counts();
            let top = 230.min(h);
            let region: Vec<u16> = c[..top * w].to_vec();
            let mut sorted = region.clone();
            sorted.sort_unstable();
            let (lo, hi) = (sorted[0] as f64, sorted[sorted.len() - 1] as f64);
            let sky_below = sorted[(sorted.len() * 3) / 10] as f64 + 0.25 * (hi - lo);
            let inside = |x: usize, y: usize| y < top && (c[y * w + x] as f64) > sky_below;
            let mut hp = Vec::new();
            let mut n_in = 0usize;
            for y in 2..top.saturating_sub(2) {
                for x in 2..w - 2 {
                    if !inside(x, y) {
                        continue;
                    }
                    n_in += 1;
                    let mut s = 0.0;
                    for dy in 0..5 {
                        for dx in 0..5 {
                            s += c[(y + dy - 2) * w + x + dx - 2] as f64;
                        }
                    }
                    hp.push(c[y * w + x] as f64 - s / 25.0);
                }
            }
            share += n_in as f64 / (w * h) as f64;
            // A frame whose region is empty (no pixel above the sky bound) has no σ.
            if !hp.is_empty() {
                sigma += robust_sigma(hp);
                with_region += 1;
            }
            let g = Rescale::MinMax.apply(&f)?;
            let feat = orb.extract(&g)?;
            let k = feat
                .keypoints
                .iter()
                .filter(|kp| inside(kp.x as usize, kp.y as usize))
                .count();
            feats += k as f64;
            fshare += k as f64 / feat.len().max(1) as f64;
        }
        let n = list.len().max(1) as f64;
        println!(
            "| {} ({} frames, {} with a region) | {:.3} | {:.1} | {:.0} | {:.3} |",
            dir.display(),
            list.len(),
            with_region,
            share / n,
            sigma / with_region.max(1) as f64,
            feats / n,
            fshare / n
        );
    }
    Ok(())
}
