//! Keypoint selection in [`KeypointSelection::OrbSlam`](super::KeypointSelection::OrbSlam) mode, as ORB-SLAM2's
//! `ComputeKeyPointsOctTree` chooses the keypoints of one level: a grid of cells of nominal
//! side `cell_size` over `[e − 3, size − e + 3)`; FAST in each cell (with the
//! minimum threshold, then per cell the corners at the initial threshold, or all of them when
//! the cell has none), non-maximum suppression within each cell, and the quadtree of
//! `distribution.rs` keeping the strongest corner of each of ~`budget` regions.

use super::distribution::Candidate;
use super::fast::{self, Corner};
use super::level::{LevelInput, LevelKeypoint, LevelScratch};

/// One row of the score map around the pixels `e..w − e` of row `y`, for [`row_maxima`]:
/// `up`, `mid` and `down` are rows `y − 1`, `y`, `y + 1` from column `e − 1` through `w − e`
/// (a row of zeros for a neighbour row in another cell); `left` and `right` hold, per pixel,
/// 0xff when its left (right) neighbour lies in the same cell and 0 otherwise.
#[derive(Clone, Copy)]
struct Rows<'a> {
    up: &'a [u8],
    mid: &'a [u8],
    down: &'a [u8],
    left: &'a [u8],
    right: &'a [u8],
}

/// Sets bit `i` of `bits` (bit `i % 64` of word `i / 64`, which the caller zeroes) when pixel
/// `i` of the row is strictly larger than each of its 8 neighbours that lie in its cell
/// (neighbours in other cells count as 0): a corner's score beats them all, a non-corner (0)
/// never does. `n = r.left.len()` pixels; `bits` holds at least `n` bits.
fn row_maxima(r: Rows<'_>, bits: &mut [u64]) {
    let n = r.left.len();
    let (up, mid, down) = (&r.up[..n + 2], &r.mid[..n + 2], &r.down[..n + 2]);
    let right = &r.right[..n];
    for (i, &l) in r.left.iter().enumerate() {
        let rt = right[i];
        let best = (mid[i] & l)
            .max(mid[i + 2] & rt)
            .max(up[i + 1])
            .max(down[i + 1])
            .max(up[i] & l)
            .max(up[i + 2] & rt)
            .max(down[i] & l)
            .max(down[i + 2] & rt);
        bits[i / 64] |= u64::from(mid[i + 1] > best) << (i % 64);
    }
}

/// The keypoints of `level` into `ls.keypoints` (module docs): FAST per cell (initial
/// threshold `ini`, else the minimum one `min`; cells of nominal side `cell`), quadtree.
pub(crate) fn select(level: LevelInput<'_>, ini: u8, min: u8, cell: usize, ls: &mut LevelScratch) {
    let Some((w, h, e)) = level.area() else {
        return;
    };
    let (plane, budget, avx2) = (level.plane, level.budget, level.avx2);
    // ORB-SLAM2: the cell grid covers [e - 3, size - e + 3); each cell runs FAST on its
    // rectangle widened by 6, so detections tile [e, size - e) by cells of side
    // ceil(extent / count).
    let (ext_x, ext_y) = ((w - 2 * e + 6) as f32, (h - 2 * e + 6) as f32);
    let n_cols = ((ext_x / cell as f32) as usize).max(1);
    let n_rows = ((ext_y / cell as f32) as usize).max(1);
    let w_cell = (ext_x / n_cols as f32).ceil() as usize;
    let h_cell = (ext_y / n_rows as f32).ceil() as usize;

    ls.map.reset(w, h);
    fast::detect(plane, (e, e, w - e, h - e), min, &mut ls.map, None, avx2);
    // Non-maximum suppression inside each cell (neighbours across a cell edge do not
    // count, as FAST ran on each cell separately), then per cell: the corners at the
    // initial threshold, or all of them when there are none.
    // Per column (row): its cell index and whether its left (upper) and right (lower)
    // neighbours lie in the same cell.
    let table = |out: &mut Vec<(u32, u8)>, size: usize, c: usize| {
        out.clear();
        out.resize(size, (0, 0));
        for (v, slot) in out.iter_mut().enumerate().take(size - e).skip(e) {
            let k = (v - e) / c;
            let (lo, hi) = (e + k * c, (e + (k + 1) * c).min(size - e));
            *slot = (k as u32, u8::from(v > lo) | (u8::from(v + 1 < hi) << 1));
        }
    };
    table(&mut ls.col_cells, w, w_cell);
    table(&mut ls.row_cells, h, h_cell);
    let n_cells = n_rows * n_cols;
    ls.cell_start.clear();
    ls.cell_start.resize(n_cells + 1, 0);
    // Column masks (0xff when the left / right neighbour lies in the same cell) for the
    // row-wise suppression.
    ls.col_left.clear();
    ls.col_right.clear();
    ls.col_left
        .extend(ls.col_cells.iter().map(|&(_, f)| 0u8.wrapping_sub(f & 1)));
    ls.col_right
        .extend(ls.col_cells.iter().map(|&(_, f)| 0u8.wrapping_sub(f >> 1)));
    ls.zero_row.clear();
    ls.zero_row.resize(w, 0);
    ls.bits.clear();
    ls.bits.resize((w - 2 * e).div_ceil(64), 0);
    ls.cells.clear();
    for y in e..h - e {
        // Row y − 2 is no longer needed: zero it (the map is kept zero between uses).
        if y >= e + 2 {
            ls.map.data[(y - 2) * w + e..(y - 1) * w - e].fill(0);
        }
        let d = &ls.map.data;
        let (i, fy) = ls.row_cells[y];
        // A neighbour row in the next cell counts as zeros.
        let up = if fy & 1 != 0 {
            &d[(y - 1) * w..y * w]
        } else {
            &ls.zero_row[..]
        };
        let down = if fy >> 1 != 0 {
            &d[(y + 1) * w..(y + 2) * w]
        } else {
            &ls.zero_row[..]
        };
        let mid = &d[y * w..(y + 1) * w];
        let rows = Rows {
            up: &up[e - 1..w - e + 1],
            mid: &mid[e - 1..w - e + 1],
            down: &down[e - 1..w - e + 1],
            left: &ls.col_left[e..w - e],
            right: &ls.col_right[e..w - e],
        };
        ls.bits.iter_mut().for_each(|b| *b = 0);
        #[cfg(target_arch = "x86_64")]
        let vector = avx2.filter(|_| rows.left.len() >= 32);
        #[cfg(not(target_arch = "x86_64"))]
        let vector: Option<()> = None;
        match vector {
            // SAFETY: the token proves AVX2; the row holds at least 32 pixels (just checked)
            // and `Rows`' slices have the lengths `avx2::row_maxima` needs (made so above).
            #[cfg(target_arch = "x86_64")]
            Some(token) => unsafe { avx2::row_maxima(token, rows, &mut ls.bits) },
            _ => row_maxima(rows, &mut ls.bits),
        }
        let row_id = i as usize * n_cols;
        for (word, &b) in ls.bits.iter().enumerate() {
            let mut b = b;
            while b != 0 {
                let x = e + word * 64 + b.trailing_zeros() as usize;
                b &= b - 1;
                let id = row_id + ls.col_cells[x].0 as usize;
                let c = Corner {
                    x: x as u32,
                    y: y as u32,
                    score: mid[x],
                };
                ls.cells.push((id as u32, c));
                ls.cell_start[id + 1] += 1;
            }
        }
    }
    for y in (e..h - e).skip((h - 2 * e).saturating_sub(2)) {
        ls.map.data[y * w + e..(y + 1) * w - e].fill(0);
    }
    // Group by cell (a counting sort keeps the row-major order within each cell).
    for id in 0..n_cells {
        ls.cell_start[id + 1] += ls.cell_start[id];
    }
    ls.grouped.clear();
    ls.grouped.resize(
        ls.cells.len(),
        Corner {
            x: 0,
            y: 0,
            score: 0,
        },
    );
    ls.cell_fill.clear();
    ls.cell_fill.extend_from_slice(&ls.cell_start[..n_cells]);
    for &(id, c) in &ls.cells {
        let slot = &mut ls.cell_fill[id as usize];
        ls.grouped[*slot as usize] = c;
        *slot += 1;
    }
    ls.candidates.clear();
    ls.positions.clear();
    let (min_border, area_w, area_h) = ((e - 3) as f32, ext_x, ext_y);
    for id in 0..n_cells {
        let group = &ls.grouped[ls.cell_start[id] as usize..ls.cell_start[id + 1] as usize];
        let strong = group.iter().any(|c| c.score >= ini);
        for &c in group {
            if !strong || c.score >= ini {
                ls.candidates.push(Candidate {
                    x: c.x as f32 - min_border,
                    y: c.y as f32 - min_border,
                    response: f32::from(c.score),
                });
                ls.positions.push((c.x, c.y));
            }
        }
    }
    for &i in ls
        .quadtree
        .distribute(&ls.candidates, area_w, area_h, budget)
    {
        let (x, y) = ls.positions[i as usize];
        ls.keypoints.push(LevelKeypoint {
            x,
            y,
            response: ls.candidates[i as usize].response,
            angle: 0.0,
        });
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Rows;
    use crate::features::simd::Avx2Token;
    use std::arch::x86_64::*;

    /// [`super::row_maxima`], 32 pixels per step; the last step overlaps the previous one
    /// (its pixels get the same bits again). Blocks whose own scores are all zero have no
    /// maximum and are skipped.
    ///
    /// # Safety
    /// `n = r.left.len() ≥ 32`, `r.right.len() ≥ n`, `r.up`, `r.mid` and `r.down` hold at
    /// least `n + 2` bytes and `bits` at least `n` bits (checked, the function panics
    /// otherwise): the blocks load bytes `s .. s + 34` of the three rows and `s .. s + 32` of
    /// the masks for starts `s ≤ n − 32`. (AVX2 is proven by the token.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn row_maxima(_: Avx2Token, r: Rows<'_>, bits: &mut [u64]) {
        let n = r.left.len();
        assert!(
            n >= 32
                && r.right.len() >= n
                && r.up.len() >= n + 2
                && r.mid.len() >= n + 2
                && r.down.len() >= n + 2
                && bits.len() * 64 >= n
        );
        let load = |p: &[u8], i: usize| _mm256_loadu_si256(p.as_ptr().add(i) as *const __m256i);
        let zero = _mm256_setzero_si256();
        let mut s = 0;
        loop {
            let c = load(r.mid, s + 1);
            if _mm256_testz_si256(c, c) == 0 {
                let (l, rt) = (load(r.left, s), load(r.right, s));
                let mut best = _mm256_max_epu8(load(r.up, s + 1), load(r.down, s + 1));
                let lefts = _mm256_max_epu8(
                    load(r.mid, s),
                    _mm256_max_epu8(load(r.up, s), load(r.down, s)),
                );
                let rights = _mm256_max_epu8(
                    load(r.mid, s + 2),
                    _mm256_max_epu8(load(r.up, s + 2), load(r.down, s + 2)),
                );
                best = _mm256_max_epu8(best, _mm256_and_si256(lefts, l));
                best = _mm256_max_epu8(best, _mm256_and_si256(rights, rt));
                // c > best ⇔ saturating c − best ≠ 0.
                let not_max = _mm256_cmpeq_epi8(_mm256_subs_epu8(c, best), zero);
                let m = !(_mm256_movemask_epi8(not_max) as u32) as u64;
                bits[s / 64] |= m << (s % 64);
                if s % 64 > 32 {
                    bits[s / 64 + 1] |= m >> (64 - s % 64);
                }
            }
            if s + 32 >= n {
                break;
            }
            s = (s + 32).min(n - 32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_and_scalar_row_maxima_agree() {
        let mut seed = 5u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 56) as u8
        };
        for n in [1usize, 31, 32, 33, 63, 64, 65, 100, 127, 128, 200, 602] {
            // Sparse scores, as FAST leaves them, and cell edges every 7 pixels.
            let mut row = || -> Vec<u8> {
                (0..n + 2)
                    .map(|_| if next() < 60 { next() } else { 0 })
                    .collect()
            };
            let (up, mid, down) = (row(), row(), row());
            let left: Vec<u8> = (0..n).map(|i| if i % 7 == 0 { 0 } else { 0xff }).collect();
            let right: Vec<u8> = (0..n).map(|i| if i % 7 == 6 { 0 } else { 0xff }).collect();
            let rows = Rows {
                up: &up,
                mid: &mid,
                down: &down,
                left: &left,
                right: &right,
            };
            let mut expected = vec![0u64; n.div_ceil(64)];
            for i in 0..n {
                let mut best = up[i + 1].max(down[i + 1]);
                if left[i] != 0 {
                    best = best.max(up[i]).max(mid[i]).max(down[i]);
                }
                if right[i] != 0 {
                    best = best.max(up[i + 2]).max(mid[i + 2]).max(down[i + 2]);
                }
                if mid[i + 1] > best {
                    expected[i / 64] |= 1 << (i % 64);
                }
            }
            let mut scalar = vec![0u64; n.div_ceil(64)];
            row_maxima(rows, &mut scalar);
            assert_eq!(scalar, expected, "scalar, {n} pixels");
            #[cfg(target_arch = "x86_64")]
            if let (Some(token), true) = (crate::features::simd::Avx2Token::detect(), n >= 32) {
                let mut vector = vec![0u64; n.div_ceil(64)];
                // SAFETY: `token` proves AVX2; the slices have the lengths asked for.
                unsafe { avx2::row_maxima(token, rows, &mut vector) };
                assert_eq!(vector, expected, "avx2, {n} pixels");
            }
        }
    }
}
