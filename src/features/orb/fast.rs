//! FAST-9 corner detection with OpenCV's corner score.
//!
//! Rosten & Drummond, "Machine learning for high-speed corner detection", ECCV 2006, and
//! Rosten, Porter & Drummond, PAMI 2010. A pixel `p` of intensity `v` is a corner at threshold
//! `t` when 9 contiguous pixels of the 16-pixel Bresenham circle of radius 3 around it are all
//! brighter than `v + t` or all darker than `v − t`.
//!
//! Let `M(p)` be the largest, over the 16 arcs of 9 contiguous circle pixels and the two
//! polarities, of the smallest `max(0, x − v)` (or `max(0, v − x)`) along the arc. Then `p` is
//! a corner at threshold `t` exactly when `M(p) > t`, and OpenCV's `cornerScore<16>` — the
//! largest threshold at which `p` is still a corner — is `M(p) − 1`. This module computes `M`
//! directly (no per-arc counting), with an AVX2 path that handles 32 pixels at a time after
//! two cheap pre-tests: OpenCV's on the four compass pixels (a 9-arc always contains two
//! adjacent compass pixels) and the same on the four diagonal-ish even pixels 2, 6, 10, 14
//! (a 9-arc contains one pixel of every opposite pair).
//!
//! Non-maximum suppression is OpenCV's: a corner survives when its score is strictly larger
//! than the score of each of its 8 neighbours, non-corners counting as 0.

use super::plane::Plane;
use crate::features::simd::Avx2Token;

/// Offsets `(dx, dy)` of the 16 circle pixels, in circular order (OpenCV's `makeOffsets`).
pub(crate) const CIRCLE: [(isize, isize); 16] = [
    (0, 3),
    (1, 3),
    (2, 2),
    (3, 1),
    (3, 0),
    (3, -1),
    (2, -2),
    (1, -3),
    (0, -3),
    (-1, -3),
    (-2, -2),
    (-3, -1),
    (-3, 0),
    (-3, 1),
    (-2, 2),
    (-1, 3),
];

/// A corner: position in level coordinates and OpenCV score (`M − 1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Corner {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// OpenCV's FAST score.
    pub score: u8,
}

/// Per-pixel scores of one level: `score` at corners, 0 elsewhere. Kept zeroed between uses:
/// [`ScoreMap::clear`] resets only the entries a detection wrote (or the user zeroes the rows
/// it detected in, as the ORB-SLAM selection does row by row).
#[derive(Clone, Debug, Default)]
pub(crate) struct ScoreMap {
    /// Row length.
    pub width: usize,
    /// The scores, row-major.
    pub data: Vec<u8>,
}

impl ScoreMap {
    /// Prepares a zeroed `width × height` map, reusing the allocation. The map stays zeroed
    /// between uses (see [`clear`](Self::clear)), so only a change of size costs a fill.
    pub fn reset(&mut self, width: usize, height: usize) {
        if self.width != width || self.data.len() != width * height {
            self.width = width;
            self.data.clear();
            self.data.resize(width * height, 0);
        }
        debug_assert!(self.data.iter().all(|&v| v == 0));
    }

    /// Zeroes the entries of `corners` (what [`detect`] wrote).
    pub fn clear(&mut self, corners: &[Corner]) {
        for c in corners {
            self.data[c.y as usize * self.width + c.x as usize] = 0;
        }
    }
}

/// `M(p)` of the pixel at buffer index `i` (see the module documentation).
#[inline]
fn arc_strength(plane: &Plane, i: usize) -> u8 {
    let v = plane.data()[i];
    let stride = plane.stride() as isize;
    let ring: [u8; 16] = std::array::from_fn(|k| {
        plane.data()[(i as isize + CIRCLE[k].1 * stride + CIRCLE[k].0) as usize]
    });
    let mut best = 0u8;
    for bright in [true, false] {
        let d: [u8; 16] = std::array::from_fn(|k| {
            if bright {
                ring[k].saturating_sub(v)
            } else {
                v.saturating_sub(ring[k])
            }
        });
        for k in 0..16 {
            let mut m = d[k];
            for j in 1..9 {
                m = m.min(d[(k + j) & 15]);
            }
            best = best.max(m);
        }
    }
    best
}

/// Runs FAST over the pixels `x0..x1 × y0..y1` of `plane` (which must keep the circle inside
/// the plane buffer: a 3-pixel margin or interior): every pixel with `M > threshold` gets its
/// score written to `map` (level-sized, zero) and, when `corners` is given, is appended to it
/// in row-major order (after clearing it). With `avx2`, rows of at least 32 pixels whose circles (and the vector loads' overhang)
/// lie in the buffer take the vector path, the others the scalar one (same corners).
pub(crate) fn detect(
    plane: &Plane,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
    threshold: u8,
    map: &mut ScoreMap,
    mut corners: Option<&mut Vec<Corner>>,
    avx2: Option<Avx2Token>,
) {
    if let Some(list) = corners.as_deref_mut() {
        list.clear();
    }
    if x0 >= x1 || y0 >= y1 {
        return;
    }
    debug_assert!(plane.border() >= 3 || (x0 >= 3 && y0 >= 3));
    for y in y0..y1 {
        #[cfg(target_arch = "x86_64")]
        if let Some(token) = avx2 {
            // One check per row (hundreds of pixels).
            if x1 - x0 >= 32 && plane.holds(x0, y, 3, 3, x1 - x0 + 2, 3) {
                // SAFETY: `token` proves AVX2, and the check just made is `avx2::row`'s bound.
                unsafe {
                    avx2::row(
                        token,
                        plane,
                        y,
                        x0,
                        x1,
                        threshold,
                        map,
                        corners.as_deref_mut(),
                    )
                };
                continue;
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = avx2;
        row_scalar(plane, y, x0, x1, threshold, map, corners.as_deref_mut());
    }
}

fn row_scalar(
    plane: &Plane,
    y: usize,
    x0: usize,
    x1: usize,
    threshold: u8,
    map: &mut ScoreMap,
    mut corners: Option<&mut Vec<Corner>>,
) {
    let stride = plane.stride() as isize;
    let compass = [3 * stride, 3, -3 * stride, -3];
    for x in x0..x1 {
        let i = plane.index(x as isize, y as isize);
        let v = plane.data()[i];
        // Compass pre-test: a 9-arc contains two adjacent compass pixels of the same side.
        let (hi, lo) = (v.saturating_add(threshold), v.saturating_sub(threshold));
        let px = |k: usize| plane.data()[(i as isize + compass[k]) as usize];
        let (c0, c1, c2, c3) = (px(0), px(1), px(2), px(3));
        let b = |c: u8| c > hi;
        let d = |c: u8| c < lo;
        let bright = (b(c0) || b(c2)) && (b(c1) || b(c3));
        let dark = (d(c0) || d(c2)) && (d(c1) || d(c3));
        if !(bright || dark) {
            continue;
        }
        let m = arc_strength(plane, i);
        if m > threshold {
            map.data[y * map.width + x] = m - 1;
            if let Some(list) = corners.as_deref_mut() {
                list.push(Corner {
                    x: x as u32,
                    y: y as u32,
                    score: m - 1,
                });
            }
        }
    }
}

/// Keeps the corners whose score is strictly larger than all 8 neighbours' in `map`
/// (OpenCV's non-maximum suppression); the neighbours must lie inside the map.
pub(crate) fn nonmax_suppression(map: &ScoreMap, corners: &[Corner], out: &mut Vec<Corner>) {
    out.clear();
    let w = map.width;
    for &c in corners {
        let i = c.y as usize * w + c.x as usize;
        let s = c.score;
        let d = &map.data;
        if s > d[i - 1]
            && s > d[i + 1]
            && s > d[i - w - 1]
            && s > d[i - w]
            && s > d[i - w + 1]
            && s > d[i + w - 1]
            && s > d[i + w]
            && s > d[i + w + 1]
        {
            out.push(c);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Corner, ScoreMap, CIRCLE};
    use crate::features::orb::plane::Plane;
    use crate::features::simd::Avx2Token;
    use std::arch::x86_64::*;

    /// One row of [`super::detect`], 32 pixels per step; the last step overlaps the previous
    /// one and masks the pixels already done. Needs `x1 - x0 >= 32`.
    ///
    /// # Safety
    /// `x1 − x0 ≥ 32` and `plane.holds(x0, y, 3, 3, x1 − x0 + 2, 3)`: the blocks start at
    /// `x0 ..= x1 − 32` and load 32 bytes at offsets of at most 3 rows and 3 columns from each
    /// start, so they read bytes `x0 − 3 ..= x1 + 2` of rows `y − 3 ..= y + 3`. (AVX2 is proven
    /// by the token; the writes to `map` and `corners` are checked.)
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn row(
        _: Avx2Token,
        plane: &Plane,
        y: usize,
        x0: usize,
        x1: usize,
        threshold: u8,
        map: &mut ScoreMap,
        mut corners: Option<&mut Vec<Corner>>,
    ) {
        debug_assert!(x1 - x0 >= 32);
        let stride = plane.stride() as isize;
        let base = plane.data().as_ptr();
        let offsets: [isize; 16] = std::array::from_fn(|k| CIRCLE[k].1 * stride + CIRCLE[k].0);
        let flip = _mm256_set1_epi8(i8::MIN);
        let t = _mm256_set1_epi8(threshold as i8);
        let t_signed = _mm256_xor_si256(t, flip);
        let one = _mm256_set1_epi8(1);
        let mut x = x0;
        let mut skip = 0u32; // lanes of the current block already handled
        loop {
            let p = base.add(plane.index(x as isize, y as isize));
            let v = _mm256_loadu_si256(p as *const __m256i);
            let hi = _mm256_xor_si256(_mm256_adds_epu8(v, t), flip);
            let lo = _mm256_xor_si256(_mm256_subs_epu8(v, t), flip);
            let c0 = _mm256_xor_si256(load(p, offsets[0]), flip);
            let c4 = _mm256_xor_si256(load(p, offsets[4]), flip);
            let c8 = _mm256_xor_si256(load(p, offsets[8]), flip);
            let c12 = _mm256_xor_si256(load(p, offsets[12]), flip);
            let bright = _mm256_and_si256(
                _mm256_or_si256(_mm256_cmpgt_epi8(c0, hi), _mm256_cmpgt_epi8(c8, hi)),
                _mm256_or_si256(_mm256_cmpgt_epi8(c4, hi), _mm256_cmpgt_epi8(c12, hi)),
            );
            let dark = _mm256_and_si256(
                _mm256_or_si256(_mm256_cmpgt_epi8(lo, c0), _mm256_cmpgt_epi8(lo, c8)),
                _mm256_or_si256(_mm256_cmpgt_epi8(lo, c4), _mm256_cmpgt_epi8(lo, c12)),
            );
            let mut pass_bright = _mm256_movemask_epi8(bright) as u32 & !skip;
            let mut pass_dark = _mm256_movemask_epi8(dark) as u32 & !skip;
            if pass_bright | pass_dark != 0 {
                // Second pre-test on the other four even circle pixels: a 9-arc holds one of
                // each opposite pair, so (2 | 10) and (6 | 14) must be on the same side too.
                let c2 = _mm256_xor_si256(load(p, offsets[2]), flip);
                let c6 = _mm256_xor_si256(load(p, offsets[6]), flip);
                let c10 = _mm256_xor_si256(load(p, offsets[10]), flip);
                let c14 = _mm256_xor_si256(load(p, offsets[14]), flip);
                let bright2 = _mm256_and_si256(
                    _mm256_or_si256(_mm256_cmpgt_epi8(c2, hi), _mm256_cmpgt_epi8(c10, hi)),
                    _mm256_or_si256(_mm256_cmpgt_epi8(c6, hi), _mm256_cmpgt_epi8(c14, hi)),
                );
                let dark2 = _mm256_and_si256(
                    _mm256_or_si256(_mm256_cmpgt_epi8(lo, c2), _mm256_cmpgt_epi8(lo, c10)),
                    _mm256_or_si256(_mm256_cmpgt_epi8(lo, c6), _mm256_cmpgt_epi8(lo, c14)),
                );
                pass_bright &= _mm256_movemask_epi8(bright2) as u32;
                pass_dark &= _mm256_movemask_epi8(dark2) as u32;
            }
            let pass = pass_bright | pass_dark;
            if pass != 0 {
                // A polarity no lane can have contributes nothing: skip its arcs.
                let m = strength(p, &offsets, v, pass_bright != 0, pass_dark != 0);
                let corner = _mm256_cmpgt_epi8(_mm256_xor_si256(m, flip), t_signed);
                let mut bits = _mm256_movemask_epi8(corner) as u32 & pass;
                if bits != 0 && corners.is_none() {
                    // Map only: OR the block's scores into the map in one store. `corner` is
                    // exact in every lane (a lane that fails a polarity's pre-test has that
                    // polarity's `M ≤ t`), the lanes already done get their own scores again,
                    // and the others hold 0 (the map is zero outside corners).
                    let at = y * map.width + x;
                    let slot = &mut map.data[at..at + 32];
                    let scores = _mm256_and_si256(_mm256_sub_epi8(m, one), corner);
                    let old = _mm256_loadu_si256(slot.as_ptr() as *const __m256i);
                    _mm256_storeu_si256(
                        slot.as_mut_ptr() as *mut __m256i,
                        _mm256_or_si256(old, scores),
                    );
                    bits = 0;
                }
                if let (true, Some(list)) = (bits != 0, corners.as_deref_mut()) {
                    let mut lanes = [0u8; 32];
                    _mm256_storeu_si256(lanes.as_mut_ptr() as *mut __m256i, m);
                    while bits != 0 {
                        let k = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        let score = lanes[k] - 1;
                        map.data[y * map.width + x + k] = score;
                        list.push(Corner {
                            x: (x + k) as u32,
                            y: y as u32,
                            score,
                        });
                    }
                }
            }
            if x + 32 >= x1 {
                break;
            }
            let next = (x + 32).min(x1 - 32);
            skip = ((1u64 << (x + 32 - next)) - 1) as u32;
            x = next;
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn load(p: *const u8, offset: isize) -> __m256i {
        _mm256_loadu_si256(p.offset(offset) as *const __m256i)
    }

    /// `M` for 32 pixels: the best 9-arc minimum of the saturated differences, for the
    /// polarities asked for (a lane that fails a polarity's pre-test cannot be a corner of it,
    /// so leaving that polarity out only lowers `M` where it stays `≤ t`).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn strength(
        p: *const u8,
        offsets: &[isize; 16],
        v: __m256i,
        bright: bool,
        dark: bool,
    ) -> __m256i {
        let mut d = [_mm256_setzero_si256(); 16];
        let mut m = _mm256_setzero_si256();
        if bright {
            for k in 0..16 {
                d[k] = _mm256_subs_epu8(load(p, offsets[k]), v);
            }
            m = best_arc(&d);
        }
        if dark {
            for k in 0..16 {
                d[k] = _mm256_subs_epu8(v, load(p, offsets[k]));
            }
            m = _mm256_max_epu8(m, best_arc(&d));
        }
        m
    }

    /// `max_k min(d[k..k+9])` over the circular sequence `d` (indices mod 16), as OpenCV's
    /// `cornerScore<16>` pairs the arcs: the arcs starting at an even `k` and at `k + 1`
    /// share the 8 pixels `k + 1 ..= k + 8`, so their best is
    /// `min(W8(k + 1), max(d[k], d[k + 9]))` with `W8(s) = min(d[s..s+8])`, and the eight
    /// `W8` of odd `s` come from pairs, then quadruples, by doubling (48 min/max in all).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn best_arc(d: &[__m256i; 16]) -> __m256i {
        // m2[j] = min(d[s], d[s + 1]) for s = 2j + 1.
        let m2: [__m256i; 8] =
            std::array::from_fn(|j| _mm256_min_epu8(d[2 * j + 1], d[(2 * j + 2) & 15]));
        // m4[j] = min(d[s..s+4]).
        let m4: [__m256i; 8] = std::array::from_fn(|j| _mm256_min_epu8(m2[j], m2[(j + 1) & 7]));
        let mut best = _mm256_setzero_si256();
        for j in 0..8 {
            // W8(2j + 1) against the pixels on either side, d[2j] and d[2j + 9].
            let w8 = _mm256_min_epu8(m4[j], m4[(j + 2) & 7]);
            let ends = _mm256_max_epu8(d[2 * j], d[(2 * j + 9) & 15]);
            best = _mm256_max_epu8(best, _mm256_min_epu8(w8, ends));
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(pixels: &[u8], w: usize, h: usize) -> Plane {
        let mut p = Plane::default();
        p.load(pixels, w, h, 8, 8);
        p
    }

    /// OpenCV's own test: 9 contiguous circle pixels strictly beyond `v ± t`.
    fn is_corner_by_counting(p: &Plane, x: usize, y: usize, t: u8) -> bool {
        let v = i32::from(p.at(x as isize, y as isize));
        let ring: Vec<i32> = (0..25)
            .map(|k| {
                let (dx, dy) = CIRCLE[k % 16];
                i32::from(p.at(x as isize + dx, y as isize + dy))
            })
            .collect();
        for sign in [1, -1] {
            let mut run = 0;
            for &r in &ring {
                if sign * (r - v) > i32::from(t) {
                    run += 1;
                    if run >= 9 {
                        return true;
                    }
                } else {
                    run = 0;
                }
            }
        }
        false
    }

    /// OpenCV's `cornerScore<16>` definition: the largest threshold that keeps the corner.
    fn score_by_search(p: &Plane, x: usize, y: usize) -> u8 {
        (0..=255u8)
            .rev()
            .find(|&t| is_corner_by_counting(p, x, y, t))
            .unwrap()
    }

    fn noise(w: usize, h: usize, seed: u64) -> Vec<u8> {
        let mut s = seed;
        (0..w * h)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 56) as u8
            })
            .collect()
    }

    #[test]
    fn a_bright_square_corner_is_found_with_its_score() {
        // A bright square on a dark background, brightest at its corners so that each corner
        // pixel is the unique maximum of its neighbourhood. The top-left corner pixel (250)
        // sees 11 contiguous background circle pixels (20), so M = 230 and the score is 229.
        let (w, h) = (40, 40);
        let mut px = vec![20u8; w * h];
        for y in 15..25usize {
            for x in 15..25usize {
                let d = (x - 15).min(24 - x) + (y - 15).min(24 - y);
                px[y * w + x] = 250 - 2 * d as u8;
            }
        }
        let p = plane(&px, w, h);
        let mut map = ScoreMap::default();
        map.reset(w, h);
        let mut corners = Vec::new();
        detect(
            &p,
            (3, 3, w - 3, h - 3),
            20,
            &mut map,
            Some(&mut corners),
            Avx2Token::detect(),
        );
        let mut kept = Vec::new();
        nonmax_suppression(&map, &corners, &mut kept);
        let at: Vec<(u32, u32)> = kept.iter().map(|c| (c.x, c.y)).collect();
        for corner in [(15, 15), (24, 15), (15, 24), (24, 24)] {
            assert!(at.contains(&corner), "{corner:?} not in {at:?}");
        }
        let c = kept.iter().find(|c| (c.x, c.y) == (15, 15)).unwrap();
        assert_eq!(c.score, 229);
        assert_eq!(c.score, score_by_search(&p, 15, 15));
        // Straight edges are not corners: an edge pixel sees only 7 background pixels.
        assert!(!corners.iter().any(|c| (c.x, c.y) == (20, 15)));
        assert!(at.len() >= 4 && at.len() <= 8, "{at:?}");
    }

    #[test]
    fn flat_image_has_no_corners() {
        let p = plane(&[128; 64 * 64], 64, 64);
        let mut map = ScoreMap::default();
        map.reset(64, 64);
        let mut corners = Vec::new();
        detect(
            &p,
            (3, 3, 61, 61),
            0,
            &mut map,
            Some(&mut corners),
            Avx2Token::detect(),
        );
        assert!(corners.is_empty());
    }

    #[test]
    fn strength_matches_opencv_counting_and_score_on_noise() {
        let (w, h) = (83, 29);
        let px = noise(w, h, 7);
        let p = plane(&px, w, h);
        for t in [0u8, 7, 20, 60] {
            let mut map = ScoreMap::default();
            map.reset(w, h);
            let mut corners = Vec::new();
            detect(
                &p,
                (3, 3, w - 3, h - 3),
                t,
                &mut map,
                Some(&mut corners),
                Avx2Token::detect(),
            );
            let mut expected = Vec::new();
            for y in 3..h - 3 {
                for x in 3..w - 3 {
                    if is_corner_by_counting(&p, x, y, t) {
                        expected.push((x as u32, y as u32, score_by_search(&p, x, y)));
                    }
                }
            }
            let got: Vec<(u32, u32, u8)> = corners.iter().map(|c| (c.x, c.y, c.score)).collect();
            assert_eq!(got, expected, "threshold {t}");
            map.clear(&corners);
            assert!(map.data.iter().all(|&v| v == 0));
        }
    }

    #[test]
    fn vector_and_scalar_rows_agree() {
        let (w, h) = (150, 20);
        let px = noise(w, h, 99);
        let p = plane(&px, w, h);
        for (x0, x1) in [(3, 147), (5, 38), (10, 42), (7, 71), (3, 140)] {
            for t in [3u8, 15, 40] {
                let mut map_b = ScoreMap::default();
                map_b.reset(w, h);
                let mut b = Vec::new();
                for y in 3..h - 3 {
                    row_scalar(&p, y, x0, x1, t, &mut map_b, Some(&mut b));
                }
                #[cfg(target_arch = "x86_64")]
                if let Some(token) = Avx2Token::detect() {
                    let (name, min_width) = ("avx2", 32);
                    if x1 - x0 < min_width {
                        continue;
                    }
                    let mut map_a = ScoreMap::default();
                    map_a.reset(w, h);
                    let mut a = Vec::new();
                    let mut map_c = ScoreMap::default();
                    map_c.reset(w, h);
                    for y in 3..h - 3 {
                        assert!(p.holds(x0, y, 3, 3, x1 - x0 + 2, 3));
                        // SAFETY: `token` proves AVX2; the bound was just checked.
                        unsafe { avx2::row(token, &p, y, x0, x1, t, &mut map_a, Some(&mut a)) };
                        // SAFETY: as above.
                        unsafe { avx2::row(token, &p, y, x0, x1, t, &mut map_c, None) };
                    }
                    assert_eq!(a, b, "{name} {x0}..{x1} t={t}");
                    assert_eq!(map_a.data, map_b.data, "{name}");
                    assert_eq!(map_c.data, map_b.data, "{name} map only");
                }
            }
        }
    }
}
