//! Tests of the whole extractor (the stages have their own tests beside their code).

use super::*;
use crate::error::Error;
use crate::features::{Extractor, Features};
use crate::frame::GrayImage;
use proptest::prelude::*;

fn image(w: u32, h: u32, mut f: impl FnMut(u32, u32) -> u8) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| image::Luma([f(x, y)]))
}

/// Smooth blobs and ramps with some texture: plenty of corners at every scale.
fn scene(w: u32, h: u32) -> GrayImage {
    image(w, h, |x, y| {
        let (x, y) = (x as f64, y as f64);
        let blobs = 70.0 * ((x * 0.045).sin() * (y * 0.06).cos())
            + 40.0 * ((x * 0.13 + y * 0.07).sin())
            + 25.0 * (((x - 300.0) * 0.21).cos() * ((y - 200.0) * 0.17).sin());
        let checker = if ((x / 23.0) as i32 + (y / 19.0) as i32) % 2 == 0 {
            30.0
        } else {
            -30.0
        };
        (128.0 + blobs + checker).clamp(0.0, 255.0) as u8
    })
}

fn noise(w: u32, h: u32, seed: u64) -> GrayImage {
    let mut s = seed;
    image(w, h, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 56) as u8
    })
}

fn both() -> [OrbExtractor; 2] {
    [
        OrbExtractor::new(OrbParams::opencv_defaults()).unwrap(),
        OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap(),
    ]
}

fn check_consistent(f: &Features, w: u32, h: u32) {
    assert_eq!(f.keypoints.len(), f.descriptors.len());
    for kp in &f.keypoints {
        assert!(
            kp.x >= 0.0 && kp.x < w as f32 && kp.y >= 0.0 && kp.y < h as f32,
            "{kp:?}"
        );
        assert!((0.0..=360.0).contains(&kp.angle), "{kp:?}");
        assert!(kp.size >= PATCH_SIZE as f32);
        assert!(kp.response.is_finite());
    }
}

#[test]
fn parameters_are_validated() {
    let ok = OrbParams::opencv_defaults();
    assert!(OrbExtractor::new(ok).is_ok());
    for bad in [
        ok.with_n_features(0),
        ok.with_scale_factor(1.0),
        ok.with_scale_factor(f32::NAN),
        ok.with_n_levels(0),
        ok.with_n_levels(33),
        ok.with_edge_threshold(2),
        ok.with_selection(KeypointSelection::OrbSlam {
            ini_threshold: 5,
            min_threshold: 9,
            cell_size: 30,
        }),
        ok.with_selection(KeypointSelection::OrbSlam {
            ini_threshold: 20,
            min_threshold: 7,
            cell_size: 4,
        }),
    ] {
        let err = OrbExtractor::new(bad).unwrap_err();
        assert!(matches!(err, Error::InvalidParameter { .. }), "{err}");
    }
    assert_eq!(OrbParams::default(), OrbParams::orbslam_defaults());
}

#[test]
fn tiny_and_flat_images_give_empty_features() {
    for ex in both() {
        for (w, h) in [(0, 0), (1, 1), (0, 7), (5, 3), (37, 37), (62, 200)] {
            let f = ex.extract(&noise(w, h, 3)).unwrap();
            if ex.params().edge_threshold >= 31 || w < 40 {
                assert!(f.is_empty(), "{w}x{h}: {}", f.len());
            }
            check_consistent(&f, w, h);
        }
        for v in [0u8, 77, 255] {
            let f = ex.extract(&image(320, 240, |_, _| v)).unwrap();
            assert!(f.is_empty());
        }
    }
}

#[test]
fn the_smallest_supported_size_works() {
    // 80 × 60: too small for OpenCV's 31-pixel edge on any level, enough for ORB-SLAM's 19.
    let [cv, slam] = both();
    let img = scene(80, 60);
    assert!(cv.extract(&img).unwrap().is_empty());
    let f = slam.extract(&img).unwrap();
    check_consistent(&f, 80, 60);
    assert!(!f.is_empty());
}

#[test]
fn budgets_are_respected_and_results_are_deterministic() {
    let img = scene(640, 512);
    let [cv, slam] = both();
    let a = cv.extract(&img).unwrap();
    check_consistent(&a, 640, 512);
    assert!(a.len() > 200 && a.len() <= 500 + 8, "{}", a.len());
    assert_eq!(a, cv.extract(&img).unwrap());
    let b = slam.extract(&img).unwrap();
    check_consistent(&b, 640, 512);
    assert!(b.len() > 800 && b.len() <= 1000 + 8 * 3, "{}", b.len());
    assert_eq!(b, slam.extract(&img).unwrap());
    // Levels in order, each at its scale.
    assert!(b.keypoints.windows(2).all(|p| p[0].octave <= p[1].octave));
    assert!(b.keypoints.iter().any(|k| k.octave == 7));
}

#[test]
fn orbslam_mode_finds_features_where_opencv_mode_starves() {
    // Low-contrast squares on a flat background: every step (10 to 14 grey levels) is below
    // OpenCV's FAST threshold of 20 and above ORB-SLAM's fallback threshold of 7.
    let img = image(320, 256, |x, y| {
        let inside = x % 24 >= 7 && x % 24 < 17 && y % 24 >= 7 && y % 24 < 17;
        100 + if inside { 12 } else { 0 } + ((x / 5 + y / 7) % 2) as u8 * 2
    });
    let [cv, slam] = both();
    let starved = cv.extract(&img).unwrap().len();
    let found = slam.extract(&img).unwrap().len();
    assert!(starved < 50, "{starved}");
    assert!(found > 200, "{found}");
}

#[test]
fn one_thread_and_many_threads_agree() {
    let img = scene(400, 300);
    for ex in both() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let one = pool.install(|| ex.extract(&img).unwrap());
        let many = ex.extract(&img).unwrap();
        assert_eq!(one, many);
    }
}

#[test]
fn orientation_follows_an_image_rotation() {
    // Rotate the scene by 90° clockwise: (x, y) → (h - 1 - y, x). Keypoints found in both
    // should have angles 90° apart and nearly identical descriptors.
    let (w, h) = (300u32, 300u32);
    let img = scene(w, h);
    let rot = GrayImage::from_fn(h, w, |x, y| *img.get_pixel(y, h - 1 - x));
    let ex = OrbExtractor::new(OrbParams::opencv_defaults().with_n_levels(1)).unwrap();
    let a = ex.extract(&img).unwrap();
    let b = ex.extract(&rot).unwrap();
    let mut matched = 0;
    let mut close = 0;
    for (ka, da) in a.keypoints.iter().zip(&a.descriptors) {
        let (rx, ry) = (h as f32 - 1.0 - ka.y, ka.x);
        if let Some((kb, db)) = b
            .keypoints
            .iter()
            .zip(&b.descriptors)
            .find(|(kb, _)| kb.x == rx && kb.y == ry)
        {
            matched += 1;
            let mut d = (kb.angle - ka.angle - 90.0).rem_euclid(360.0);
            d = d.min(360.0 - d);
            if d < 0.1 && da.hamming(db) <= 8 {
                close += 1;
            }
        }
    }
    assert!(matched > 100, "{matched}");
    assert!(close * 10 >= matched * 9, "{close}/{matched}");
}

#[test]
fn extractor_is_shareable_across_threads() {
    let ex = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
    let img = scene(200, 160);
    let expected = ex.extract(&img).unwrap();
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| assert_eq!(ex.extract(&img).unwrap(), expected));
        }
    });
    let cloned = ex.clone();
    assert_eq!(cloned.extract(&img).unwrap(), expected);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_images_never_panic(w in 0u32..180, h in 0u32..140, seed in any::<u64>(), smooth in 0u32..4) {
        let mut img = noise(w, h, seed);
        for _ in 0..smooth {
            // Box-smooth to get fewer, larger structures.
            let src = img.clone();
            img = GrayImage::from_fn(w, h, |x, y| {
                let mut s = 0u32;
                let mut n = 0u32;
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (u, v) = (x as i64 + dx, y as i64 + dy);
                        if u >= 0 && v >= 0 && (u as u32) < w && (v as u32) < h {
                            s += u32::from(src.get_pixel(u as u32, v as u32).0[0]);
                            n += 1;
                        }
                    }
                }
                image::Luma([(s / n) as u8])
            });
        }
        for ex in both() {
            let f = ex.extract(&img).unwrap();
            check_consistent(&f, w, h);
        }
    }
}
