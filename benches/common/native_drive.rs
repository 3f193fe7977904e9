//! Real ORB descriptors of the 100 drive frames from the native extractor, and the k = 10,
//! L = 5 TF-IDF / L1 vocabulary trained on them, both cached under `target/bench-cache/` so
//! that a bench starts in about a second once they exist.
//!
//! Pipeline: `thermal/fieldscale-drive/0000.png … 0099.png` (found through
//! `$THERMAL_VPR_DATA`, else `../shared/data`) → [`Rescale::MinMax`] (min-max AGC) →
//! [`OrbExtractor`] with [`OrbParams::orbslam_defaults`] and 1000 features (ORB-SLAM's
//! selection: about 1000 per frame) → one descriptor list per frame. The vocabulary is trained
//! with [`TrainParams::default`] (k = 10, L = 5, TF-IDF, L1, seed 0) on those 100 lists.

use std::path::PathBuf;

use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::preprocess::Rescale;
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Descriptor, Extractor, Preprocessor, ThermalFrame};

use super::cache_dir;

/// The folder holding `thermal/`: `$THERMAL_VPR_DATA`, else `../shared/data`.
pub fn data_root() -> PathBuf {
    std::env::var_os("THERMAL_VPR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| super::root().join("../shared/data"))
}

/// The folder of the drive frames; panics with a clear message when the data is missing.
pub fn drive_dir() -> PathBuf {
    let dir = data_root().join("thermal/fieldscale-drive");
    assert!(
        dir.is_dir(),
        "real thermal data not found: set THERMAL_VPR_DATA to the folder holding thermal/ \
         (tried {})",
        dir.display()
    );
    dir
}

const MAGIC: &[u8; 8] = b"TVPRDSC1";

fn write_dump(path: &std::path::Path, images: &[Vec<Descriptor>]) {
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&(images.len() as u32).to_le_bytes());
    for image in images {
        bytes.extend_from_slice(&(image.len() as u32).to_le_bytes());
        for d in image {
            bytes.extend_from_slice(&d.0);
        }
    }
    let staged = path.with_extension("tmp");
    std::fs::write(&staged, &bytes).unwrap();
    std::fs::rename(&staged, path).unwrap();
}

/// Native ORB (ORB-SLAM selection, 1000 features) descriptors of the 100 drive frames, one
/// list per frame in frame order; extracted once, then read from the cache.
pub fn native_orb1000() -> Vec<Vec<Descriptor>> {
    drive_orb(
        "drive-native-orb1000.bin",
        OrbParams::orbslam_defaults().with_n_features(1000),
    )
}

/// Native ORB descriptors of the 100 drive frames (min-max AGC) with `params`, one list per
/// frame in frame order; extracted once, then read from `target/bench-cache/<name>`.
pub fn drive_orb(name: &str, params: OrbParams) -> Vec<Vec<Descriptor>> {
    let path = cache_dir().join(name);
    if path.exists() {
        return super::read_dump(&path);
    }
    let dir = drive_dir();
    let orb = OrbExtractor::new(params).unwrap();
    let images: Vec<Vec<Descriptor>> = (0..100)
        .map(|i| {
            let frame = ThermalFrame::load(dir.join(format!("{i:04}.png"))).unwrap();
            let image = Rescale::MinMax.apply(&frame).unwrap();
            orb.extract(&image).unwrap().descriptors
        })
        .collect();
    write_dump(&path, &images);
    images
}

/// The k = 10, L = 5, TF-IDF, L1 vocabulary (seed 0) trained on [`native_orb1000`], cached
/// in native format.
pub fn native_k10l5() -> Vocabulary {
    let path = cache_dir().join("drive-native-orb1000-k10l5.tvoc");
    if let Ok(v) = Vocabulary::load(&path) {
        return v;
    }
    let voc = Vocabulary::train(&native_orb1000(), &TrainParams::default(), &NoProgress).unwrap();
    voc.save(&path).unwrap();
    voc
}
