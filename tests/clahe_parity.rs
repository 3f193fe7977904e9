//! Our CLAHE against OpenCV's `cv::CLAHE` (the `opencv` feature): the same 8-bit output, pixel
//! for pixel, for image sizes that are and are not multiples of the tile grid.
//!
//! `cargo test --release --features opencv --test clahe_parity`
#![cfg(feature = "opencv")]

use opencv::core::{Mat, Size};
use opencv::prelude::*;
use thermal_vpr::preprocess::{Clahe, Rescale};
use thermal_vpr::GrayImage;

/// A smooth ramp with blobs and noise: every tile has a histogram worth clipping.
fn image(w: u32, h: u32, seed: u64) -> GrayImage {
    let mut x = seed | 1;
    GrayImage::from_fn(w, h, |u, v| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let base = 60.0 + 80.0 * (u as f64 / w as f64) + 30.0 * ((v as f64) / 9.0).sin();
        image::Luma([(base + (x % 24) as f64).clamp(0.0, 255.0) as u8])
    })
}

fn opencv_clahe(img: &GrayImage, clip: f64, tx: i32, ty: i32) -> Vec<u8> {
    let src = Mat::new_rows_cols_with_data(
        img.height() as i32,
        img.width() as i32,
        img.as_raw().as_slice(),
    )
    .unwrap();
    let mut clahe = opencv::imgproc::create_clahe(clip, Size::new(tx, ty)).unwrap();
    let mut dst = Mat::default();
    clahe.apply(&src, &mut dst).unwrap();
    dst.data_bytes().unwrap().to_vec()
}

#[test]
fn clahe_matches_opencv_for_divisible_and_other_sizes() {
    for (w, h, tx, ty, clip) in [
        (640, 512, 8, 8, 2.0),
        (640, 510, 8, 8, 2.0), // height not a multiple: OpenCV pads both sides
        (641, 512, 8, 8, 2.0), // width not a multiple
        (640, 512, 6, 8, 2.0), // a grid that does not divide the width
        (101, 77, 8, 8, 4.0),
        (33, 20, 3, 5, 0.0),
    ] {
        let img = image(w, h, (w * 7 + h) as u64);
        let ours = Clahe::new(Rescale::MinMax, clip, tx, ty)
            .unwrap()
            .equalise(&img);
        let theirs = opencv_clahe(&img, clip, tx as i32, ty as i32);
        let differ = ours
            .as_raw()
            .iter()
            .zip(&theirs)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            differ, 0,
            "{w}x{h}, tiles {tx}x{ty}, clip {clip}: {differ} pixels differ from OpenCV"
        );
    }
}
