//! Keypoint selection in [`KeypointSelection::OrbSlam`](super::KeypointSelection::OrbSlam) mode, as ORB-SLAM2's
//! `ComputeKeyPointsOctTree` chooses the keypoints of one level: a grid of cells of nominal
//! side `cell_size` over `[e − 3, size − e + 3)`; FAST in each cell (with the
//! minimum threshold, then per cell the corners at the initial threshold, or all of them when
//! the cell has none), non-maximum suppression within each cell, and the quadtree of
//! `distribution.rs` keeping the strongest corner of each of ~`budget` regions.

use super::distribution::Candidate;
use super::fast::{self, Corner};
use super::level::{LevelInput, LevelKeypoint, LevelScratch};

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
    fast::detect(
        plane,
        (e, e, w - e, h - e),
        min,
        &mut ls.map,
        &mut ls.corners,
        avx2,
    );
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
    // Branch-free: every corner is written, the count advances only for maxima.
    ls.cells.clear();
    ls.cells.resize(
        ls.corners.len(),
        (
            0,
            Corner {
                x: 0,
                y: 0,
                score: 0,
            },
        ),
    );
    let mut kept = 0;
    let d = &ls.map.data;
    for &c in &ls.corners {
        let (x, y) = (c.x as usize, c.y as usize);
        let (j, fx) = ls.col_cells[x];
        let (i, fy) = ls.row_cells[y];
        let at = y * w + x;
        // Neighbours in the next cell count as 0 (masks are 0x00 or 0xff).
        let (l, r) = (0u8.wrapping_sub(fx & 1), 0u8.wrapping_sub(fx >> 1));
        let (u, b) = (0u8.wrapping_sub(fy & 1), 0u8.wrapping_sub(fy >> 1));
        let best = (d[at - 1] & l)
            .max(d[at + 1] & r)
            .max(d[at - w] & u)
            .max(d[at + w] & b)
            .max(d[at - w - 1] & l & u)
            .max(d[at - w + 1] & r & u)
            .max(d[at + w - 1] & l & b)
            .max(d[at + w + 1] & r & b);
        let is_max = usize::from(c.score > best);
        let id = i as usize * n_cols + j as usize;
        ls.cells[kept] = (id as u32, c);
        ls.cell_start[id + 1] += is_max as u32;
        kept += is_max;
    }
    ls.cells.truncate(kept);
    ls.map.clear(&ls.corners);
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
