//! Noise statistics of a thermal camera, measured on an ordered sequence of raw frames: the
//! figures `../shared/reference/sthereo-conditions.md` §2 lists for the real camera (temporal
//! σ, per-pixel static pattern σ, frame range), plus the σ of its column and row patterns.
//!
//! It lives with the datasets because it is a measurement on any folder of raw frames (a real
//! drive, an STheReO sequence, a synthetic one), not part of the generator; the synthetic
//! sensor (`synth::sensor`) is calibrated with it, and `tvpr sensor-stats DIR` prints it.
//!
//! # Algorithm
//!
//! Frames `f_0 … f_{n−1}` (n ≥ 2, all the same size, at least 7×7, 16-bit containers, none
//! flat), in the order given:
//!
//! 1. **Frame range.** `m_i`, `M_i` = the smallest and largest count of frame i. Reported: the
//!    median over frames of `m_i` and of `M_i` (for an even n, the mean of the two middle
//!    values).
//! 2. **Sky region.** The pixels whose count is ≤ `m_i + 0.3·(M_i − m_i)` in *every* frame
//!    (the lowest 30 % of each frame's range; in a driving sequence, the sky), kept where
//!    their whole 7×7 window is such a pixel and lies in the frame (an erosion by 3 pixels:
//!    the median of step 4 then never reaches across the sky line, whose edge would read as
//!    a row or column pattern). No such pixel: [`Error::Empty`].
//! 3. **Temporal σ.** For each consecutive pair, the differences `d = f_{i+1} − f_i` over the
//!    sky pixels (integers). Their robust σ ([`robust_sigma_of_integers`]): the median m and
//!    the MAD taken on the piecewise-linear CDF that spreads each integer k uniformly over
//!    [k − ½, k + ½], turned into the σ of the Gaussian whose rounded samples have that MAD
//!    (for σ ≳ 2, 1.4826·MAD with Sheppard's correction √(σ² − 1/12)). A plain MAD of integer
//!    differences is confined to steps of ½ (σ steps of 1.4826·½ ≈ 0.74 in d); this is not.
//!    The pair's temporal σ is that over √2 (d is the difference of two independent noises);
//!    reported: the median over the n − 1 pairs (robust to a frame repeated, to an FFC or to
//!    a passing object between two frames).
//! 4. **Static pattern.** For 20 frames spread evenly over the sequence (indices
//!    `round(k·(n − 1)/19)`, k = 0…19; all frames if n < 20), the residual
//!    `r_i = f_i − median₇ₓ₇(f_i)` at each sky pixel (the median of the 49 counts of its 7×7
//!    window); `R = mean of r_i` over those frames (the scene moves between them, the pattern
//!    does not; the temporal noise averages down to σ_t/√20). Reported: the robust σ
//!    (`1.4826·MAD`, exact sample median) of R over the sky pixels.
//! 5. **Column σ.** In each column u with at least 16 sky pixels, its sky pixels in row order
//!    are split into a top half A and a bottom half B (⌊n_u/2⌋ each, the middle one dropped
//!    for an odd count); `a_u`, `b_u` = the means of R over each half (a median responds to
//!    the line's level by less than 1 when the half holds a fixed, skewed sample of the other
//!    lines' pattern). The column pattern is common to both halves, the per-pixel pattern
//!    independent between them, so with `s_u = (a_u + b_u)/2` and `e_u = (a_u − b_u)/2`, the
//!    column σ is `√max(0, σ_r(s)² − σ_r(e)²)`, σ_r the robust σ (1.4826·MAD) over the
//!    columns: the spread of the per-column level of the static pattern with the per-pixel
//!    pattern's share of it (σ_p²/n_u) taken out. Fewer than 8 such columns:
//!    [`Error::Empty`]. Since R is taken against a 7×7 median, only the column-to-column part
//!    of a column pattern shows: independent column offsets c_u read as the σ of
//!    `c_u − mean(c_{u−3..=u+3})`, ≈ 0.93·σ_c (tested); what varies smoothly across columns
//!    is left out with the scene. The estimate has a floor: with no column pattern it reads
//!    up to about 1.5 counts where the per-pixel pattern is 20 counts and 22 pixels per half.
//! 6. **Row σ.** The same with rows for columns: in each row with at least 16 sky pixels, its
//!    left and right halves (in column order). Fewer than 8 such rows: [`Error::Empty`].
//!
//! The reference's temporal σ "≈ 2.1 counts" is, to the digit, the plain MAD estimate for a
//! MAD of exactly 2 counts (1.4826·2/√2 = 2.097); step 3 does not round to those steps.
//!
//! Frames are read twice (pass 1: ranges and the sky region; pass 2: the statistics), never
//! held all at once, so a long folder needs the memory of three frames plus the sky region.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::frame::ThermalFrame;

/// The share of each frame's range, from its minimum, that sky pixels stay within.
pub const SKY_FRACTION: f64 = 0.3;
/// The side of the median window of the static pattern.
pub const MEDIAN_WINDOW: usize = 7;
/// The number of frames the static pattern is averaged over.
pub const STATIC_FRAMES: usize = 20;
/// The fewest sky pixels a column (a row) needs to count towards the column (row) σ.
pub const MIN_LINE_PIXELS: usize = 16;
/// The fewest such columns (rows) the column (row) σ needs.
pub const MIN_LINES: usize = 8;

/// The noise figures of a sequence of frames (see the module documentation for how each is
/// measured). Counts are the frames' own units.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorStats {
    /// Frames measured.
    pub frames: usize,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Pixels in the sky region (within the lowest 30 % of the range in every frame, with
    /// their whole 7×7 window).
    pub sky_pixels: usize,
    /// Temporal noise σ, counts.
    pub temporal_sigma: f64,
    /// Per-pixel static pattern σ, counts.
    pub static_sigma: f64,
    /// Frames the static pattern was averaged over.
    pub static_frames: usize,
    /// Column pattern σ, counts.
    pub column_sigma: f64,
    /// Columns the column σ was measured on.
    pub columns: usize,
    /// Row pattern σ, counts.
    pub row_sigma: f64,
    /// Rows the row σ was measured on.
    pub rows: usize,
    /// Median over frames of the frame minimum, counts.
    pub range_min: f64,
    /// Median over frames of the frame maximum, counts.
    pub range_max: f64,
}

impl SensorStats {
    /// Measures frames held in memory (named `frame <i>` in errors).
    pub fn of_frames(frames: &[ThermalFrame]) -> Result<Self> {
        measure(
            frames.len(),
            &|i| PathBuf::from(format!("frame {i}")),
            &|i| Ok(frames[i].clone()),
        )
    }

    /// Measures image files, in the order given (errors name the file at fault).
    pub fn of_files(paths: &[PathBuf]) -> Result<Self> {
        measure(paths.len(), &|i| paths[i].clone(), &|i| {
            ThermalFrame::load(&paths[i])
        })
    }

    /// Measures the frames of a folder: its PNG and TIFF files in file-name order (see
    /// [`frame_files`]), at most `max_frames` of them (the first ones) if given.
    pub fn of_folder(dir: &Path, max_frames: Option<usize>) -> Result<Self> {
        let mut files = frame_files(dir)?;
        if let Some(n) = max_frames {
            files.truncate(n);
        }
        Self::of_files(&files)
    }
}

/// The frame files of `dir` in file-name order: its `.png`, `.tif` and `.tiff` files (any
/// case); for an STheReO sequence folder (one holding `image/stereo_thermal_14_left`), those
/// of that folder. If some of the names are frame numbers (all digits: `0042.png`,
/// `<ns>.png`), the others (a stray `still.png`) are left out: they are not part of the
/// sequence. No image: [`Error::Empty`]; not a folder: [`Error::Dataset`].
pub fn frame_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let sthereo = dir.join("image").join("stereo_thermal_14_left");
    let dir = if sthereo.is_dir() {
        sthereo
    } else {
        dir.to_path_buf()
    };
    if !dir.is_dir() {
        return Err(Error::Dataset {
            path: dir,
            reason: "not a folder".into(),
        });
    }
    let files = super::sthereo::list_image_files(&dir)?;
    let numbered = |p: &PathBuf| {
        p.file_stem()
            .and_then(|s| s.to_str())
            .is_some_and(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
    };
    let files: Vec<PathBuf> = if files.iter().any(numbered) {
        files.into_iter().filter(numbered).collect()
    } else {
        files
    };
    if files.is_empty() {
        return Err(Error::Empty(format!(
            "{} holds no PNG or TIFF images",
            dir.display()
        )));
    }
    Ok(files)
}

/// Checks one frame against the first one (size, bit depth, flatness); returns its min/max.
fn check(
    frame: &ThermalFrame,
    name: &Path,
    first: Option<(u32, u32, &Path)>,
) -> Result<(u16, u16)> {
    let unsupported = |reason: String| Error::UnsupportedImage {
        path: name.to_path_buf(),
        reason,
    };
    if frame.bit_depth() != 16 {
        return Err(unsupported(format!(
            "{}-bit image: the sensor statistics need raw counts (16-bit containers)",
            frame.bit_depth()
        )));
    }
    let (w, h) = (frame.width(), frame.height());
    if let Some((w0, h0, name0)) = first {
        if (w, h) != (w0, h0) {
            return Err(Error::Dataset {
                path: name.to_path_buf(),
                reason: format!("{w}x{h}, but {} is {w0}x{h0}", name0.display()),
            });
        }
    }
    if (w as usize) < MEDIAN_WINDOW || (h as usize) < MEDIAN_WINDOW {
        return Err(unsupported(format!(
            "{w}x{h} is smaller than the {MEDIAN_WINDOW}x{MEDIAN_WINDOW} median window"
        )));
    }
    let (lo, hi) = frame.min_max();
    if lo == hi {
        return Err(unsupported(format!(
            "flat frame (every count is {lo}): it has no range to find the sky in"
        )));
    }
    Ok((lo, hi))
}

/// The median of a non-empty slice (mean of the middle two for an even length); reorders it.
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let mid = n / 2;
    let (_, &mut hi, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// 1.4826·MAD of real values (exact sample medians); reorders `v`. `v` must not be empty.
pub fn robust_sigma(v: &mut [f64]) -> f64 {
    let m = median(v);
    for x in v.iter_mut() {
        *x = (*x - m).abs();
    }
    1.4826 * median(v)
}

/// The median and the median absolute deviation of integer samples given as weights of
/// consecutive values (`w[k]` for the k-th value), both taken on the piecewise-linear CDF that
/// spreads each value k uniformly over [k − ½, k + ½]; in units of values from the first.
/// `None` if the weights sum to zero.
fn spread_median_mad(w: &[f64]) -> Option<(f64, f64)> {
    let total: f64 = w.iter().sum();
    if total <= 0.0 {
        return None;
    }
    // cum[k] = weight below value k.
    let mut cum = Vec::with_capacity(w.len() + 1);
    let mut acc = 0.0;
    cum.push(0.0);
    for &c in w {
        acc += c;
        cum.push(acc);
    }
    let cdf = |x: f64| -> f64 {
        let y = x + 0.5;
        if y <= 0.0 {
            return 0.0;
        }
        let k = y.floor() as usize;
        if k >= w.len() {
            return 1.0;
        }
        (cum[k] + w[k] * (y - k as f64)) / total
    };
    let span = w.len() as f64;
    // Bisection for f(x) = ½ with f non-decreasing.
    let solve = |f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64| {
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.5 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let m = solve(&cdf, -1.0, span);
    let mad = solve(&|t: f64| cdf(m + t) - cdf(m - t), 0.0, span + 1.0);
    Some((m, mad))
}

/// The error function (Abramowitz & Stegun 7.1.26, absolute error < 1.5·10⁻⁷).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = ((((1.061_405_429 * t - 1.453_152_027) * t + 1.421_413_741) * t - 0.284_496_736)
        * t
        + 0.254_829_592)
        * t;
    (1.0 - poly * (-x * x).exp()).copysign(x)
}

/// The spread MAD (as in [`spread_median_mad`]) of a Gaussian of σ `sigma` and mean `mean`
/// (in [−½, ½]) whose samples are rounded to integers.
fn rounded_gaussian_mad(sigma: f64, mean: f64) -> f64 {
    let half = (8.0 * sigma).ceil() as i64 + 2;
    let phi = |x: f64| 0.5 * (1.0 + erf((x - mean) / (sigma * std::f64::consts::SQRT_2)));
    let w: Vec<f64> = (-half..=half)
        .map(|k| phi(k as f64 + 0.5) - phi(k as f64 - 0.5))
        .collect();
    spread_median_mad(&w).map_or(0.0, |(_, mad)| mad)
}

/// The robust σ of integer samples given as a histogram of consecutive values (`counts[k]`
/// samples of the k-th value; the σ does not depend on where the values start): the median m
/// and the MAD are taken on the piecewise-linear CDF that spreads each integer k uniformly
/// over [k − ½, k + ½] (so that they are not confined to steps of ½), and the σ returned is
/// that of the Gaussian, centred on m, whose samples rounded to integers have the same MAD
/// (found by bisection; for a Gaussian of σ ≳ 2 this is 1.4826·MAD with Sheppard's
/// correction √(σ² − 1/12)). Exact for rounded Gaussian samples of any σ, as robust as the
/// MAD otherwise. 0 when the MAD is at or below that of a zero σ (all samples equal); `None`
/// if there are no samples.
pub fn robust_sigma_of_integers(counts: &[u64]) -> Option<f64> {
    let w: Vec<f64> = counts.iter().map(|&c| c as f64).collect();
    let (m, mad) = spread_median_mad(&w)?;
    let mean = m - m.round();
    if mad <= rounded_gaussian_mad(1e-6, mean) {
        return Some(0.0);
    }
    // The rounded Gaussian's MAD grows with σ; bracket, then bisect.
    let (mut lo, mut hi) = (1e-6, 1.0);
    while rounded_gaussian_mad(hi, mean) < mad && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if rounded_gaussian_mad(mid, mean) < mad {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The indices of the frames the static pattern is averaged over.
fn static_indices(n: usize) -> Vec<usize> {
    if n <= STATIC_FRAMES {
        return (0..n).collect();
    }
    let mut v: Vec<usize> = (0..STATIC_FRAMES)
        .map(|k| ((k * (n - 1)) as f64 / (STATIC_FRAMES - 1) as f64).round() as usize)
        .collect();
    v.dedup();
    v
}

/// The pixels of `mask` (`w × h`) whose whole (2r + 1)² window lies in `mask` and in the
/// frame (a separable erosion: a horizontal run of 2r + 1, then a vertical one).
fn erode(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let n = 2 * r + 1;
    let mut across = vec![false; w * h];
    for v in 0..h {
        let row = &mask[v * w..(v + 1) * w];
        let mut run = 0;
        for (u, &m) in row.iter().enumerate() {
            run = if m { run + 1 } else { 0 };
            if run >= n {
                across[v * w + u - r] = true;
            }
        }
    }
    let mut out = vec![false; w * h];
    for u in 0..w {
        let mut run = 0;
        for v in 0..h {
            run = if across[v * w + u] { run + 1 } else { 0 };
            if run >= n {
                out[(v - r) * w + u] = true;
            }
        }
    }
    out
}

/// The 7×7 median residual `f − median` at each pixel of `sky` (interior pixels).
fn median_residuals(frame: &ThermalFrame, sky: &[u32]) -> Vec<f64> {
    let w = frame.width() as usize;
    let c = frame.counts();
    let r = MEDIAN_WINDOW / 2;
    sky.par_iter()
        .map_init(
            || Vec::with_capacity(MEDIAN_WINDOW * MEDIAN_WINDOW),
            |win, &p| {
                let p = p as usize;
                let (u, v) = (p % w, p / w);
                win.clear();
                for vv in v - r..=v + r {
                    win.extend_from_slice(&c[vv * w + u - r..=vv * w + u + r]);
                }
                let mid = win.len() / 2;
                let (_, &mut m, _) = win.select_nth_unstable(mid);
                c[p] as f64 - m as f64
            },
        )
        .collect()
}

/// The robust σ of the temporal differences between two frames over the sky pixels.
fn pair_sigma(a: &ThermalFrame, b: &ThermalFrame, sky: &[u32]) -> f64 {
    // Differences lie in −65535..=65535; histogram only the span they occupy.
    let (ca, cb) = (a.counts(), b.counts());
    let d = |p: u32| cb[p as usize] as i64 - ca[p as usize] as i64;
    let (lo, hi) = sky.iter().fold((i64::MAX, i64::MIN), |(lo, hi), &p| {
        (lo.min(d(p)), hi.max(d(p)))
    });
    let mut hist = vec![0u64; (hi - lo + 1) as usize];
    for &p in sky {
        hist[(d(p) - lo) as usize] += 1;
    }
    robust_sigma_of_integers(&hist).unwrap_or(0.0) / std::f64::consts::SQRT_2
}

/// The σ of a pattern common to each group of values (the sky pixels of one column or one
/// row, in order) with what is independent between the group's two halves taken out (module
/// documentation, step 5). `None` if fewer than [`MIN_LINES`] groups have at least
/// [`MIN_LINE_PIXELS`] values.
fn halves_sigma(groups: &mut [Vec<f64>]) -> Option<(f64, usize)> {
    let (mut s, mut e) = (Vec::new(), Vec::new());
    for g in groups.iter_mut().filter(|g| g.len() >= MIN_LINE_PIXELS) {
        let half = g.len() / 2;
        let odd = g.len() % 2;
        let (first, rest) = g.split_at_mut(half);
        let second = &mut rest[odd..];
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (a, b) = (mean(first), mean(second));
        s.push(0.5 * (a + b));
        e.push(0.5 * (a - b));
    }
    if s.len() < MIN_LINES {
        return None;
    }
    let lines = s.len();
    let (ss, se) = (robust_sigma(&mut s), robust_sigma(&mut e));
    Some(((ss * ss - se * se).max(0.0).sqrt(), lines))
}

fn measure(
    n: usize,
    name: &(dyn Fn(usize) -> PathBuf + Sync),
    load: &(dyn Fn(usize) -> Result<ThermalFrame> + Sync),
) -> Result<SensorStats> {
    if n == 0 {
        return Err(Error::Empty("no frames to measure".into()));
    }
    if n < 2 {
        return Err(Error::Empty(format!(
            "one frame ({}): the temporal noise needs at least 2 consecutive frames",
            name(0).display()
        )));
    }
    // Pass 1: ranges and the sky region.
    let first = load(0)?;
    let name0 = name(0);
    let (w, h) = (first.width(), first.height());
    let (wu, hu) = (w as usize, h as usize);
    let mut sky_mask = vec![true; wu * hu];
    let mut mins = Vec::with_capacity(n);
    let mut maxs = Vec::with_capacity(n);
    for i in 0..n {
        let frame = if i == 0 { first.clone() } else { load(i)? };
        let (lo, hi) = check(&frame, &name(i), (i > 0).then_some((w, h, name0.as_path())))?;
        mins.push(lo as f64);
        maxs.push(hi as f64);
        let threshold = lo as f64 + SKY_FRACTION * (hi as f64 - lo as f64);
        for (m, &c) in sky_mask.iter_mut().zip(frame.counts()) {
            *m &= c as f64 <= threshold;
        }
    }
    drop(first);
    let r = MEDIAN_WINDOW / 2;
    let core = erode(&sky_mask, wu, hu, r);
    let sky: Vec<u32> = (0..wu * hu)
        .filter(|&p| core[p])
        .map(|p| p as u32)
        .collect();
    if sky.is_empty() {
        return Err(Error::Empty(format!(
            "no pixel stays within the lowest {:.0} % of the frame range in all {n} frames: \
             no sky region to measure the noise in",
            SKY_FRACTION * 100.0
        )));
    }
    // Pass 2: temporal pairs and the static pattern.
    let chosen = static_indices(n);
    let mut next_static = chosen.iter().peekable();
    let mut resid_sum = vec![0.0f64; sky.len()];
    let mut pair_sigmas = Vec::with_capacity(n - 1);
    let mut prev: Option<ThermalFrame> = None;
    for i in 0..n {
        let frame = load(i)?;
        // The file may have changed since pass 1.
        check(&frame, &name(i), Some((w, h, name0.as_path())))?;
        if next_static.peek() == Some(&&i) {
            next_static.next();
            for (s, r) in resid_sum.iter_mut().zip(median_residuals(&frame, &sky)) {
                *s += r;
            }
        }
        if let Some(p) = &prev {
            pair_sigmas.push(pair_sigma(p, &frame, &sky));
        }
        prev = Some(frame);
    }
    let k = chosen.len() as f64;
    let resid: Vec<f64> = resid_sum.iter().map(|s| s / k).collect();
    let static_sigma = robust_sigma(&mut resid.clone());
    // Group the static pattern by column and by row (`sky` is row-major, so each group is in
    // order along its line).
    let mut by_column: Vec<Vec<f64>> = vec![Vec::new(); wu];
    let mut by_row: Vec<Vec<f64>> = vec![Vec::new(); hu];
    for (&p, &r) in sky.iter().zip(&resid) {
        by_column[p as usize % wu].push(r);
        by_row[p as usize / wu].push(r);
    }
    let too_few = |line: &str| {
        Error::Empty(format!(
            "the sky region ({} pixels) has fewer than {MIN_LINES} {line}s with at least \
             {MIN_LINE_PIXELS} pixels: no {line} pattern to measure",
            sky.len()
        ))
    };
    let (column_sigma, columns) = halves_sigma(&mut by_column).ok_or_else(|| too_few("column"))?;
    let (row_sigma, rows) = halves_sigma(&mut by_row).ok_or_else(|| too_few("row"))?;
    Ok(SensorStats {
        frames: n,
        width: w,
        height: h,
        sky_pixels: sky.len(),
        temporal_sigma: median(&mut pair_sigmas),
        static_sigma,
        static_frames: chosen.len(),
        column_sigma,
        columns,
        row_sigma,
        rows,
        range_min: median(&mut mins),
        range_max: median(&mut maxs),
    })
}

// The test frames come from the synthetic world's random generator.
#[cfg(all(test, feature = "synth"))]
mod tests {
    use super::*;
    use crate::synth::rng::Rng;

    /// What the test frames hold: a cold "sky" in the top `sky_rows` rows (about 1000 counts,
    /// a gentle vertical gradient) over a warm scene (about 4000), with per-pixel and
    /// per-column static patterns, temporal noise and a frame-wide offset that jumps once (an
    /// FFC), all Gaussian with the σ given, rounded to integer counts.
    struct Spec {
        width: usize,
        height: usize,
        sky_rows: usize,
        frames: usize,
        pixel: f64,
        column: f64,
        row: f64,
        temporal: f64,
    }

    /// The column and row offsets `frames(spec, seed)` draws.
    fn lines(spec: &Spec, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Rng::new(seed, 1);
        for _ in 0..spec.width * spec.height {
            rng.normal();
        }
        let column = (0..spec.width)
            .map(|_| spec.column * rng.normal())
            .collect();
        let row = (0..spec.height).map(|_| spec.row * rng.normal()).collect();
        (column, row)
    }

    /// The robust σ of `x[i] − mean(x[i−3..=i+3])` over `range`: a line pattern as it shows
    /// against a 7×7 median that the per-pixel pattern dominates.
    fn high_passed(x: &[f64], range: std::ops::Range<usize>) -> f64 {
        let mut v: Vec<f64> = range
            .map(|i| x[i] - x[i - 3..=i + 3].iter().sum::<f64>() / 7.0)
            .collect();
        robust_sigma(&mut v)
    }

    fn frames(spec: &Spec, seed: u64) -> Vec<ThermalFrame> {
        let (w, h) = (spec.width, spec.height);
        let mut rng = Rng::new(seed, 1);
        let pixel: Vec<f64> = (0..w * h).map(|_| spec.pixel * rng.normal()).collect();
        let column: Vec<f64> = (0..w).map(|_| spec.column * rng.normal()).collect();
        let row: Vec<f64> = (0..h).map(|_| spec.row * rng.normal()).collect();
        (0..spec.frames)
            .map(|i| {
                let jump = if i >= spec.frames / 2 { 7.0 } else { 0.0 };
                let data = (0..w * h)
                    .map(|p| {
                        let (u, v) = (p % w, p / w);
                        let scene = if v < spec.sky_rows {
                            1000.0 + 0.5 * v as f64
                        } else {
                            4000.0 + 50.0 * ((u + 3 * i) % 7) as f64
                        };
                        let c = scene
                            + jump
                            + pixel[p]
                            + column[u]
                            + row[v]
                            + spec.temporal * rng.normal();
                        c.round().clamp(0.0, 16383.0) as u16
                    })
                    .collect();
                ThermalFrame::new(w as u32, h as u32, 16, data).unwrap()
            })
            .collect()
    }

    fn spec() -> Spec {
        Spec {
            width: 160,
            height: 100,
            sky_rows: 50,
            frames: 40,
            pixel: 0.0,
            column: 0.0,
            row: 0.0,
            temporal: 0.0,
        }
    }

    fn within(got: f64, want: f64, tol: f64) -> bool {
        (got - want).abs() <= tol * want
    }

    #[test]
    fn temporal_sigma_is_recovered_without_the_steps_of_a_plain_mad() {
        // Rounding to counts adds 1/12 count² to the noise the frames carry.
        for sigma in [0.8, 1.3, 1.8, 2.1, 3.5] {
            let f = frames(
                &Spec {
                    temporal: sigma,
                    pixel: 5.0,
                    ..spec()
                },
                3,
            );
            let s = SensorStats::of_frames(&f).unwrap();
            let want = (sigma * sigma + 1.0 / 12.0).sqrt();
            assert!(
                within(s.temporal_sigma, want, 0.04),
                "σ {sigma}: measured {} want {want}",
                s.temporal_sigma
            );
        }
    }

    #[test]
    fn static_pattern_is_averaged_over_frames_and_pixels_are_counted() {
        // Temporal noise as large as the pattern: averaged over 20 frames it adds σ_t²/20;
        // a single frame would read √(6² + 6²) = 8.5.
        let f = frames(
            &Spec {
                pixel: 6.0,
                temporal: 6.0,
                ..spec()
            },
            5,
        );
        let s = SensorStats::of_frames(&f).unwrap();
        let want = (36.0f64 + 36.0 / 20.0).sqrt();
        assert!(
            within(s.static_sigma, want, 0.05),
            "{} vs {want}",
            s.static_sigma
        );
        assert_eq!(s.static_frames, 20);
        assert_eq!(s.frames, 40);
        // Rows 3..47 of the sky (the top 3 rows are border, the last 3 border the warm
        // scene) and columns 3..157.
        assert_eq!(s.sky_pixels, 44 * 154);
        // A pattern without columns has no column σ, though the pixels are noisy.
        assert!(s.column_sigma < 0.15 * 6.0, "{}", s.column_sigma);
    }

    #[test]
    fn column_and_row_sigma_take_the_pixel_pattern_out() {
        // A strong per-pixel pattern (σ 20): a plain per-column mean over the 44 sky rows would
        // carry 20/√44 ≈ 3.0 of it, a plain per-row mean over 154 columns 1.6. Compared with the
        // line pattern actually drawn, as it shows against the 7×7 median (`high_passed`).
        let wide = |column: f64| Spec {
            width: 640,
            pixel: 20.0,
            column,
            temporal: 1.5,
            frames: 24,
            ..spec()
        };
        let tall = |row: f64| Spec {
            width: 160,
            height: 640,
            sky_rows: 590,
            pixel: 20.0,
            column: 6.0,
            row,
            temporal: 1.5,
            frames: 24,
        };
        for seed in 0..3 {
            let sp = wide(6.0);
            let s = SensorStats::of_frames(&frames(&sp, seed)).unwrap();
            let want = high_passed(&lines(&sp, seed).0, 3..637);
            assert!(
                within(s.column_sigma, want, 0.12),
                "{} vs {want}",
                s.column_sigma
            );
            assert_eq!((s.columns, s.rows), (634, 44));
            let s = SensorStats::of_frames(&frames(&wide(0.0), seed)).unwrap();
            assert!(
                s.column_sigma < 1.5,
                "no column pattern: {}",
                s.column_sigma
            );
            let sp = tall(5.0);
            let s = SensorStats::of_frames(&frames(&sp, seed)).unwrap();
            let want = high_passed(&lines(&sp, seed).1, 3..587);
            assert!(within(s.row_sigma, want, 0.12), "{} vs {want}", s.row_sigma);
            assert_eq!((s.columns, s.rows), (154, 584));
            let s = SensorStats::of_frames(&frames(&tall(0.0), seed)).unwrap();
            assert!(s.row_sigma < 1.0, "no row pattern: {}", s.row_sigma);
        }
    }

    #[test]
    fn frame_range_is_the_median_of_the_frame_extremes() {
        let mut f = frames(&spec(), 1);
        // Frame i: minimum 900 − i at (5, 5), maximum 6000 + 10 i at (100, 90).
        for (i, frame) in f.iter_mut().enumerate() {
            let mut c = frame.counts().to_vec();
            c[5 * 160 + 5] = 900 - i as u16;
            c[90 * 160 + 100] = 6000 + 10 * i as u16;
            *frame = ThermalFrame::new(160, 100, 16, c).unwrap();
        }
        let s = SensorStats::of_frames(&f).unwrap();
        assert_eq!(s.range_min, 900.0 - 19.5);
        assert_eq!(s.range_max, 6000.0 + 195.0);
    }

    #[test]
    fn robust_sigma_of_a_discretised_gaussian() {
        // Counts of a Gaussian of σ rounded to integers, from its CDF.
        let phi = |x: f64| 0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2));
        for sigma in [0.3, 0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.4, 6.0] {
            let counts: Vec<u64> = (-40..=40)
                .map(|k| {
                    let p = phi((k as f64 + 0.5) / sigma) - phi((k as f64 - 0.5) / sigma);
                    (p * 1e9).round() as u64
                })
                .collect();
            let got = robust_sigma_of_integers(&counts).unwrap();
            // Exact for rounded Gaussian samples but for the 10⁻⁹ rounding of the counts
            // (a plain 1.4826·MAD would read 1.4826 at σ 0.85 and 1.0 alike).
            assert!(within(got, sigma, 1e-3), "σ {sigma}: {got}");
        }
        assert_eq!(robust_sigma_of_integers(&[0, 0]), None);
        assert_eq!(robust_sigma(&mut [1.0, 2.0, 3.0, 4.0, 100.0]), 1.4826);
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        assert!(matches!(SensorStats::of_frames(&[]), Err(Error::Empty(_))));
        let f = frames(&spec(), 2);
        assert!(matches!(
            SensorStats::of_frames(&f[..1]),
            Err(Error::Empty(_))
        ));
        // Different sizes.
        let mut g = f.clone();
        g[3] = ThermalFrame::new(10, 10, 16, vec![5; 100]).unwrap();
        let e = SensorStats::of_frames(&g).unwrap_err();
        assert!(
            matches!(e, Error::Dataset { .. }) && e.to_string().contains("frame 3"),
            "{e}"
        );
        // 8-bit frames.
        let mut g = f.clone();
        g[2] = ThermalFrame::new(160, 100, 8, vec![7; 16000]).unwrap();
        let e = SensorStats::of_frames(&g).unwrap_err();
        assert!(matches!(e, Error::UnsupportedImage { .. }), "{e}");
        // A flat frame.
        let mut g = f.clone();
        g[0] = ThermalFrame::new(160, 100, 16, vec![2000; 16000]).unwrap();
        let e = SensorStats::of_frames(&g).unwrap_err();
        assert!(
            matches!(e, Error::UnsupportedImage { .. }) && e.to_string().contains("flat"),
            "{e}"
        );
        // Frames smaller than the median window.
        let tiny = vec![ThermalFrame::new(5, 5, 16, (0..25).collect()).unwrap(); 3];
        assert!(matches!(
            SensorStats::of_frames(&tiny),
            Err(Error::UnsupportedImage { .. })
        ));
        // No pixel is cold in every frame: the cold half swaps sides.
        let mut g = f.clone();
        for frame in g.iter_mut().skip(1).step_by(2) {
            let mut c = frame.counts().to_vec();
            c.reverse();
            *frame = ThermalFrame::new(160, 100, 16, c).unwrap();
        }
        assert!(matches!(SensorStats::of_frames(&g), Err(Error::Empty(_))));
        // A sky two columns wide has no column σ.
        let narrow: Vec<ThermalFrame> = f
            .iter()
            .map(|frame| {
                let c = frame
                    .counts()
                    .iter()
                    .enumerate()
                    .map(|(p, &c)| {
                        if (10..19).contains(&(p % 160)) {
                            c
                        } else {
                            c.max(4000)
                        }
                    })
                    .collect();
                ThermalFrame::new(160, 100, 16, c).unwrap()
            })
            .collect();
        let e = SensorStats::of_frames(&narrow).unwrap_err();
        assert!(
            matches!(e, Error::Empty(_)) && e.to_string().contains("columns"),
            "{e}"
        );
    }

    #[test]
    fn folders_are_read_in_name_order_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            SensorStats::of_folder(dir.path(), None),
            Err(Error::Empty(_))
        ));
        assert!(matches!(
            SensorStats::of_folder(&dir.path().join("missing"), None),
            Err(Error::Dataset { .. })
        ));
        let f = frames(
            &Spec {
                temporal: 2.0,
                pixel: 8.0,
                frames: 24,
                ..spec()
            },
            9,
        );
        for (i, frame) in f.iter().enumerate() {
            frame
                .save_png16(dir.path().join(format!("{i:04}.png")))
                .unwrap();
        }
        // A stray image whose name is not a frame number is not part of the sequence.
        ThermalFrame::new(160, 100, 16, vec![9; 16000])
            .unwrap()
            .save_png16(dir.path().join("still.png"))
            .unwrap();
        let from_folder = SensorStats::of_folder(dir.path(), None).unwrap();
        assert_eq!(from_folder, SensorStats::of_frames(&f).unwrap());
        assert_eq!(
            SensorStats::of_folder(dir.path(), Some(10)).unwrap(),
            SensorStats::of_frames(&f[..10]).unwrap()
        );
        // An 8-bit frame in the middle is named.
        let gray = image::GrayImage::from_pixel(160, 100, image::Luma([3u8]));
        crate::frame::save_gray_png(&gray, dir.path().join("0007.png")).unwrap();
        let e = SensorStats::of_folder(dir.path(), None).unwrap_err();
        assert!(
            e.to_string().contains("0007.png") && e.to_string().contains("8-bit"),
            "{e}"
        );
        // A truncated file is named too.
        std::fs::write(dir.path().join("0007.png"), b"\x89PNG\r\n").unwrap();
        let e = SensorStats::of_folder(dir.path(), None).unwrap_err();
        assert!(e.to_string().contains("0007.png"), "{e}");
    }
}
