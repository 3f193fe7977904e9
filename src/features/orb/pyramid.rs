//! The scale pyramid: level `k` is the image shrunk by `s^k` (`s` the scale factor).
//!
//! As in OpenCV's `ORB_Impl::detectAndCompute` (4.x): the level scale is
//! `(f32) pow(s, k)` computed in double precision, the level size is
//! `round_half_even(cols / scale) × round_half_even(rows / scale)` in single precision, level
//! 0 is the input and level `k` is resized from level `k − 1` (not from level 0) with the
//! bit-exact bilinear interpolation of [`resize`](super::resize); every level is stored with a
//! BORDER_REFLECT_101 margin. Levels that would be empty are dropped, so a tiny image has
//! fewer levels (possibly none).

use super::plane::Plane;
use super::resize::{resize_linear_exact, ResizeScratch};
use crate::features::simd::Avx2Token;

/// Scale and size of one pyramid level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LevelGeometry {
    /// Factor from level coordinates to level-0 coordinates (`s^k`).
    pub scale: f32,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
}

/// The geometry of up to `n_levels` levels of a `width × height` image; stops at the first
/// level with a zero side.
pub(crate) fn geometry(
    width: usize,
    height: usize,
    scale_factor: f32,
    n_levels: usize,
) -> Vec<LevelGeometry> {
    let mut levels = Vec::with_capacity(n_levels);
    for k in 0..n_levels {
        let scale = f64::from(scale_factor).powf(k as f64) as f32;
        let w = (width as f32 / scale).round_ties_even() as usize;
        let h = (height as f32 / scale).round_ties_even() as usize;
        if w == 0 || h == 0 {
            break;
        }
        levels.push(LevelGeometry {
            scale,
            width: w,
            height: h,
        });
    }
    levels
}

/// Builds the pyramid of the tightly packed `width × height` image `pixels` into `planes`
/// (one per entry of `levels`, reusing their allocations), each with a margin of `border`
/// (at least 16) pixels of which the innermost `reach` are filled.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn build(
    pixels: &[u8],
    width: usize,
    height: usize,
    levels: &[LevelGeometry],
    border: usize,
    reach: usize,
    planes: &mut Vec<Plane>,
    scratch: &mut Vec<ResizeScratch>,
) {
    planes.resize_with(levels.len(), Plane::default);
    scratch.resize_with(levels.len(), ResizeScratch::default);
    let avx2 = Avx2Token::detect();
    let Some(first) = levels.first() else {
        return;
    };
    debug_assert_eq!((first.width, first.height), (width, height));
    planes[0].load(pixels, width, height, border, reach);
    for k in 1..levels.len() {
        let (done, rest) = planes.split_at_mut(k);
        next_level(
            &done[k - 1],
            &mut rest[0],
            &levels[k],
            border,
            reach,
            &mut scratch[k],
            avx2,
        );
    }
}

/// Level `k + 1` into `dst` from level `k` in `src`: resize, then fill `reach` pixels of the
/// margin of width `border`.
pub(crate) fn next_level(
    src: &Plane,
    dst: &mut Plane,
    geometry: &LevelGeometry,
    border: usize,
    reach: usize,
    scratch: &mut ResizeScratch,
    avx2: Option<Avx2Token>,
) {
    dst.reshape(geometry.width, geometry.height, border);
    resize_linear_exact(src, dst, scratch, avx2);
    dst.fill_border_reflect101(reach);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opencv_level_sizes_for_a_640x512_frame() {
        let g = geometry(640, 512, 1.2, 8);
        let sizes: Vec<(usize, usize)> = g.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(
            sizes,
            [
                (640, 512),
                (533, 427),
                (444, 356),
                (370, 296),
                (309, 247),
                (257, 206),
                (214, 171),
                (179, 143)
            ]
        );
        assert_eq!(g[0].scale, 1.0);
        assert!((g[7].scale - 1.2f32.powi(7)).abs() < 1e-5);
    }

    #[test]
    fn tiny_images_lose_their_empty_levels() {
        // 1/1.2, 1/1.44, 1/1.728 round to 1; 1/2.0736 rounds to 0.
        assert_eq!(geometry(1, 1, 1.2, 8).len(), 4);
        assert!(geometry(0, 5, 1.2, 8).is_empty());
        let g = geometry(3, 2, 2.0, 8);
        assert_eq!(g.len(), 2); // 3×2, then round(1.5)=2 × 1, then 1 × round(0.5)=0
    }

    #[test]
    fn every_level_has_its_geometry_and_a_filled_margin() {
        let (w, h) = (97, 61);
        let pixels: Vec<u8> = (0..w * h).map(|i| (i * 13 % 256) as u8).collect();
        let levels = geometry(w, h, 1.2, 8);
        let mut planes = Vec::new();
        build(&pixels, w, h, &levels, 20, 20, &mut planes, &mut Vec::new());
        assert_eq!(planes.len(), levels.len());
        for (p, g) in planes.iter().zip(&levels) {
            assert_eq!((p.width(), p.height()), (g.width, g.height));
            assert_eq!(p.at(-1, 3), p.at(1, 3));
            assert_eq!(p.at(3, g.height as isize), p.at(3, g.height as isize - 2));
        }
        assert_eq!(planes[0].row(5), &pixels[5 * w..6 * w]);
    }
}
