//! Inputs shared by the vocabulary benches: real ORB descriptors of the thermal drive frames
//! and the vocabularies trained on them (cached under `target/bench-cache/`).
//!
//! The descriptors come from our native ORB in OpenCV mode, which is bit-identical to
//! OpenCV 4.6's `cv::ORB` (see `tests/orb_parity.rs`): the 100 frames of
//! `thermal/fieldscale-drive`, min-max AGC to 8 bits, 2300 features with FAST threshold 4 →
//! 227,489 training descriptors (about the size the peers' figures in
//! `../shared/reference/bow-libraries.md` were measured with), and 1000 features with
//! threshold 4 → exactly 1000 per frame for transforms.
//!
//! Without the thermal data ([`have_data`]) the benches that need it print why and measure
//! nothing, so that `cargo test --all-targets` (which runs each bench once) still passes.
#![allow(dead_code)]

pub mod bootstrap;
pub mod cpu_time;
pub mod native_drive;
pub mod scale;

use std::path::{Path, PathBuf};

use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::Descriptor;

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether the real thermal drive frames are there; prints why a bench is skipped when not.
pub fn have_data() -> bool {
    let dir = native_drive::data_root().join("thermal/fieldscale-drive");
    if !dir.is_dir() {
        eprintln!(
            "skipped: the real thermal frames are not at {} (set THERMAL_VPR_DATA to the folder \
             holding thermal/)",
            dir.display()
        );
    }
    dir.is_dir()
}

fn read_dump(path: &Path) -> Vec<Vec<Descriptor>> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"TVPRDSC1",
        "{}: not a descriptor dump",
        path.display()
    );
    let n = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let mut at = 12;
    let mut images = Vec::with_capacity(n);
    for _ in 0..n {
        let count = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        at += 4;
        images.push(Descriptor::from_rows(&bytes[at..at + 32 * count]).unwrap());
        at += 32 * count;
    }
    images
}

/// Training set: one `Vec` per frame (227,489 descriptors in all).
pub fn training_descriptors() -> Vec<Vec<Descriptor>> {
    native_drive::drive_orb("drive-opencv-orb2300-fast4.bin", opencv_mode(2300))
}

/// Query images of exactly 1000 descriptors each.
pub fn query_descriptors() -> Vec<Vec<Descriptor>> {
    native_drive::drive_orb("drive-opencv-orb1000-fast4.bin", opencv_mode(1000))
}

/// OpenCV-mode ORB (OpenCV's defaults) with FAST threshold 4 and `n` features.
fn opencv_mode(n: usize) -> thermal_vpr::features::OrbParams {
    use thermal_vpr::features::{KeypointSelection, OrbParams, ScoreType};
    OrbParams::opencv_defaults()
        .with_n_features(n)
        .with_selection(KeypointSelection::OpenCv {
            fast_threshold: 4,
            score: ScoreType::Harris,
        })
}

/// The bench cache folder.
pub fn cache_dir() -> PathBuf {
    let dir = root().join("target/bench-cache");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The k = 10, L = 5, TF-IDF, L1 vocabulary trained (seed 0) on [`training_descriptors`],
/// cached in native format.
pub fn k10l5() -> (Vocabulary, PathBuf) {
    let path = cache_dir().join("drive-k10l5.tvoc");
    if let Ok(v) = Vocabulary::load(&path) {
        return (v, path);
    }
    let params = TrainParams {
        k: 10,
        depth: 5,
        ..TrainParams::default()
    };
    let voc = Vocabulary::train(&training_descriptors(), &params, &NoProgress).unwrap();
    voc.save(&path).unwrap();
    (voc, path)
}

/// The k10L5 vocabulary exported as `ORBvoc.txt`.
pub fn k10l5_txt() -> PathBuf {
    let path = cache_dir().join("drive-k10l5.txt");
    if !path.exists() {
        k10l5().0.export_orbvoc(&path).unwrap();
    }
    path
}

/// A synthetic vocabulary of ORBvoc's size: the complete k = 10, L = 6 tree (1,111,111
/// nodes, 1,000,000 words) with pseudo-random descriptors and weights, built through the
/// `ORBvoc.txt` importer and cached in native format.
pub fn k10l6_synthetic() -> (Vocabulary, PathBuf) {
    let path = cache_dir().join("synthetic-k10l6.tvoc");
    if let Ok(v) = Vocabulary::load(&path) {
        return (v, path);
    }
    let mut state = 1u64;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut text = String::from("10 6  0 0\n");
    // DBoW2 order: expand a node (its 10 children get consecutive ids), then recurse.
    let mut next_id = 1u32;
    fn expand(
        id: u32,
        level: u32,
        next_id: &mut u32,
        text: &mut String,
        next: &mut dyn FnMut() -> u64,
    ) {
        use std::fmt::Write;
        let first = *next_id;
        *next_id += 10;
        for _ in 0..10 {
            let leaf = level + 1 == 6;
            write!(text, "{id} {} ", leaf as u8).unwrap();
            for _ in 0..4 {
                for b in next().to_le_bytes() {
                    write!(text, "{b} ").unwrap();
                }
            }
            let weight = if leaf {
                (next() % 1_000_000) as f64 / 1e5
            } else {
                0.0
            };
            writeln!(text, " {weight}").unwrap();
        }
        if level + 1 < 6 {
            for c in first..first + 10 {
                expand(c, level + 1, next_id, text, next);
            }
        }
    }
    expand(0, 0, &mut next_id, &mut text, &mut next);
    let voc = Vocabulary::from_orbvoc_str(&text).unwrap();
    assert_eq!(voc.word_count(), 1_000_000);
    voc.save(&path).unwrap();
    (voc, path)
}

/// Our descriptors as kornia-bow's 4 × u64 features.
pub fn to_kornia(descs: &[Descriptor]) -> Vec<kornia_bow::metric::Feature<u64, 4>> {
    descs
        .iter()
        .map(|d| kornia_bow::orb_slam3::pack_orb_descriptor(&d.0))
        .collect()
}
