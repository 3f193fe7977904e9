//! Keypoint selection in [`KeypointSelection::OpenCv`](super::KeypointSelection::OpenCv) mode, as OpenCV 4.x
//! `ORB_Impl::detectAndCompute` chooses the keypoints of one level: FAST with one threshold
//! over the level less `edge_threshold − 1` (at least 3) on each side, OpenCV's 3 × 3
//! non-maximum suppression, corners within `edge_threshold` of the border dropped, then the
//! best `2 × budget` by FAST score kept and of those the best `budget` by Harris response
//! ([`ScoreType::Harris`]), or directly the best `budget` by FAST score ([`ScoreType::Fast`]).

use super::fast::{self, Corner};
use super::harris;
use super::level::{LevelInput, LevelKeypoint, LevelScratch};
use super::params::ScoreType;
use super::selection;

/// The keypoints of `level` into `ls.keypoints` (module docs): FAST at `threshold`, border
/// filter, best `2·budget` by FAST score, best `budget` by Harris response (or best `budget`
/// by FAST score).
pub(crate) fn select(
    level: LevelInput<'_>,
    threshold: u8,
    score: ScoreType,
    ls: &mut LevelScratch,
) {
    let Some((w, h, e)) = level.area() else {
        return;
    };
    let (plane, budget, avx2) = (level.plane, level.budget, level.avx2);
    // Corners one pixel beyond the kept area are needed for the suppression.
    let region = (
        (e - 1).max(3),
        (e - 1).max(3),
        (w - e + 1).min(w - 3),
        (h - e + 1).min(h - 3),
    );
    ls.map.reset(w, h);
    fast::detect(
        plane,
        region,
        threshold,
        &mut ls.map,
        Some(&mut ls.corners),
        avx2,
    );
    fast::nonmax_suppression(&ls.map, &ls.corners, &mut ls.kept);
    ls.map.clear(&ls.corners);
    let inside = |c: &Corner| {
        let (x, y) = (c.x as usize, c.y as usize);
        x >= e && x < w - e && y >= e && y < h - e
    };
    ls.kept.retain(inside);
    match score {
        ScoreType::Harris => {
            selection::retain_best(&mut ls.kept, 2 * budget, |c| f32::from(c.score));
            ls.keypoints.extend(ls.kept.iter().map(|c| LevelKeypoint {
                x: c.x,
                y: c.y,
                response: harris::response(plane, c.x as usize, c.y as usize, avx2),
                angle: 0.0,
            }));
            selection::retain_best(&mut ls.keypoints, budget, |k| k.response);
        }
        ScoreType::Fast => {
            selection::retain_best(&mut ls.kept, budget, |c| f32::from(c.score));
            ls.keypoints.extend(ls.kept.iter().map(|c| LevelKeypoint {
                x: c.x,
                y: c.y,
                response: f32::from(c.score),
                angle: 0.0,
            }));
        }
    }
}
