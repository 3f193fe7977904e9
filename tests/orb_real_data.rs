//! Both ORB extractors on every real thermal image under `thermal/`: a defined result, never
//! a panic, on odd sizes (120 × 120 to 640 × 512), nearly flat frames and 8-bit views of
//! 14-bit counts; and the ORB-SLAM selection gives about the requested number of features on
//! the low-contrast drive frames, where OpenCV's selection starves.

mod common;

use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::{Extractor, Features, GrayImage, ThermalFrame};

fn check(f: &Features, image: &GrayImage, what: &str) {
    assert_eq!(f.keypoints.len(), f.descriptors.len(), "{what}");
    for k in &f.keypoints {
        assert!(
            k.x >= 0.0 && k.y >= 0.0 && k.x < image.width() as f32 && k.y < image.height() as f32,
            "{what}: {k:?}"
        );
        assert!(
            k.angle.is_finite() && k.response.is_finite(),
            "{what}: {k:?}"
        );
    }
}

#[test]
#[ignore = "reads the real thermal images (../shared/data or $THERMAL_VPR_DATA)"]
fn every_real_image_gives_a_defined_result_with_both_selections() {
    let cv = OrbExtractor::new(OrbParams::opencv_defaults()).unwrap();
    let slam = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
    #[cfg(feature = "opencv")]
    let reference =
        thermal_vpr::features::opencv::OpenCvOrb::new(OrbParams::opencv_defaults()).unwrap();
    let files = common::image_files(&common::data_dir().join("thermal"));
    assert!(files.len() >= 100, "{} images", files.len());
    for path in &files {
        let frame = ThermalFrame::load(path).unwrap();
        let image = common::opencv_agc::min_max_agc(&frame);
        let what = path.display().to_string();
        check(&cv.extract(&image).unwrap(), &image, &what);
        check(&slam.extract(&image).unwrap(), &image, &what);
        #[cfg(feature = "opencv")]
        check(&reference.extract(&image).unwrap(), &image, &what);
    }
}

#[test]
#[ignore = "reads the real drive frames (../shared/data or $THERMAL_VPR_DATA)"]
fn orbslam_selection_delivers_the_requested_features_on_drive_frames() {
    let slam = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
    let cv = OrbExtractor::new(OrbParams::opencv_defaults().with_n_features(1000)).unwrap();
    let (mut n_slam, mut n_cv, mut fewest) = (0usize, 0usize, usize::MAX);
    let frames = common::drive_frames();
    for path in &frames {
        let image = common::opencv_agc::min_max_agc(&ThermalFrame::load(path).unwrap());
        let f = slam.extract(&image).unwrap();
        fewest = fewest.min(f.len());
        n_slam += f.len();
        n_cv += cv.extract(&image).unwrap().len();
    }
    let (mean_slam, mean_cv) = (n_slam as f64 / 100.0, n_cv as f64 / 100.0);
    println!(
        "features per drive frame (1000 requested): ORB-SLAM selection {mean_slam:.1} \
         (fewest {fewest}), OpenCV selection {mean_cv:.1}"
    );
    // ORB-SLAM's selection returns fewer than requested where a level has too few corners
    // (the top levels of these frames; ORB-SLAM2 itself behaves so); it must still come close.
    assert!((900.0..=1030.0).contains(&mean_slam), "{mean_slam}");
    assert!(fewest >= 850, "{fewest}");
    // OpenCV's selection, with its single threshold of 20, starves on these frames.
    assert!(mean_cv < 0.8 * mean_slam, "{mean_cv} vs {mean_slam}");
}

/// FNV-1a (64-bit) over every keypoint field (`x`, `y`, `size`, `angle`, `response` as their
/// `f32` bits, `octave`) and every descriptor byte of each frame's features, in order.
fn features_hash(extractor: &OrbExtractor, frames: &[std::path::PathBuf]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for path in frames {
        let image = common::opencv_agc::min_max_agc(&ThermalFrame::load(path).unwrap());
        let f = extractor.extract(&image).unwrap();
        eat(&(f.len() as u64).to_le_bytes());
        for (k, d) in f.keypoints.iter().zip(&f.descriptors) {
            for v in [k.x, k.y, k.size, k.angle, k.response] {
                eat(&v.to_bits().to_le_bytes());
            }
            eat(&[k.octave]);
            eat(d.as_bytes());
        }
    }
    h
}

/// Speed work on the native ORB must not change its output: the features of both selections
/// on the 100 drive frames (preprocessed as `benches/orb.rs` does) hash to the values the
/// code of commit cf4fe9f gave (obtained by running this test there, on x86-64 with AVX2 and
/// FMA; the scalar paths are held equal to the vector ones by the unit tests). A deliberate
/// change of the output must update these values and say why.
#[test]
#[ignore = "reads the real drive frames (../shared/data or $THERMAL_VPR_DATA)"]
fn features_on_drive_frames_are_bit_identical_to_the_recorded_ones() {
    let frames = common::drive_frames();
    let cases = [
        (
            "orbslam_defaults",
            OrbParams::orbslam_defaults(),
            0x4d31_aece_20b4_8dba,
        ),
        (
            "opencv_defaults",
            OrbParams::opencv_defaults(),
            0x4c80_8eab_c375_4436,
        ),
        (
            "opencv_defaults 1000",
            OrbParams::opencv_defaults().with_n_features(1000),
            0xbc84_b6c6_d1c5_81e5,
        ),
    ];
    let mut failures = Vec::new();
    for (name, params, expected) in cases {
        let got = features_hash(&OrbExtractor::new(params).unwrap(), &frames);
        println!("{name}: {got:#018x}");
        if got != expected {
            failures.push(format!("{name}: {got:#018x}, recorded {expected:#018x}"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
