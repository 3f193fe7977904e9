//! Raw frames to model input tensors, and model outputs to 8-bit images.
//!
//! **Input** (identical to the training side, `train/thermal_translator/data.py`): for a frame
//! of counts `I` (W0 × H0) and a model taking `[1, C, H, W]` in the range `[a, b]`
//! (`[-1, 1]` for every model of ours):
//!
//! 0. for a model trained with a top crop `f` (metadata `thermal_vpr.top_crop`), only the top
//!    `R = ⌊f·H0 + 0.5⌋` rows of `I` (at least 1) are kept: the paper's STheReO script keeps
//!    the top 640×400 of the 640×512 frames (`f = 0.78125`), which leaves the ego car's hood
//!    out. Everything below sees the cropped frame, and the translation is W0 × R
//!    ([`InputLayout::kept_rows`]);
//! 1. `lo = min I`, `hi = max I`; `u = (I − lo)/(hi − lo)` in f64, or `u = 0` everywhere for a
//!    flat frame (`hi == lo`; the same convention as min-max AGC, so a flat frame becomes all
//!    `a` = −1); `x = a + (b − a)·u` rounded to f32 (`2u − 1` for `[-1, 1]`);
//! 2. resize `x` to W × H with the antialiased bilinear filter of
//!    [`resample`](super::resample) and clamp to `[a, b]`;
//! 3. replicate the plane to C = 3 channels if the model wants 3.
//!
//! **Output** `y` of shape `[1, C', H', W']`, C' ∈ {1, 3}, nominally in `(a, b)`:
//!
//! 1. any NaN or infinity is an error ([`Error::Model`], "NaN in output");
//! 2. `v = (y − a)/(b − a)` (so `(y + 1)/2`);
//! 3. with `stretch` (MUNIT's `save_image(normalize=True)`, torchvision's `make_grid`
//!    normalisation): `v = (v − m)/max(M − m, 1e-5)` with `m`, `M` the minimum and maximum
//!    over all channels of the image; without it `v = clip(v, 0, 1)`;
//! 4. per channel `q = ⌊255·v + 0.5⌋` clipped to [0, 255] — the 8-bit image a PNG of the
//!    translation would hold (torchvision's `mul(255).add_(0.5).clamp_(0, 255)`);
//! 5. gray = mean of the C' channels (f32);
//! 6. resize the gray plane back to W0 × H0 with the same antialiased bilinear filter and
//!    round: `⌊g + 0.5⌋` clipped to [0, 255].
//!
//! With one channel and no resize, steps 5–6 leave `q` unchanged.

use std::path::Path;

use super::resample::resize_plane;
use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};

/// What a model's image input looks like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputLayout {
    /// Channels, 1 or 3.
    pub channels: usize,
    /// Height in pixels.
    pub height: usize,
    /// Width in pixels.
    pub width: usize,
    /// The value range `[a, b]` the model expects (and produces).
    pub range: (f32, f32),
    /// The top fraction of a frame's rows the model sees (`thermal_vpr.top_crop`, in
    /// `(0, 1]`); `None`: the whole frame.
    pub top_crop: Option<f64>,
}

impl InputLayout {
    /// The rows of a frame `frame_height` rows high that the model sees (input step 0):
    /// `⌊f·H0 + 0.5⌋` clamped to `[1, H0]`, or all of them without a top crop.
    pub fn kept_rows(&self, frame_height: u32) -> u32 {
        match self.top_crop {
            None => frame_height,
            Some(f) => {
                ((f * f64::from(frame_height) + 0.5).floor() as u32).clamp(1, frame_height.max(1))
            }
        }
    }

    /// Number of values of one input tensor, `C · H · W`.
    pub fn len(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// True for a zero-sized layout (never the case for a loaded model).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The model input for `frame` (see the module docs), `C · H · W` values in NCHW order.
pub fn frame_to_input(frame: &ThermalFrame, layout: &InputLayout) -> Vec<f32> {
    let rows = layout.kept_rows(frame.height()) as usize;
    let counts = &frame.counts()[..rows * frame.width() as usize];
    let (lo, hi) = counts
        .iter()
        .fold((u16::MAX, u16::MIN), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    let (a, b) = (f64::from(layout.range.0), f64::from(layout.range.1));
    let (lo, hi) = (f64::from(lo), f64::from(hi));
    let plane: Vec<f32> = counts
        .iter()
        .map(|&c| {
            let u = if hi > lo {
                (f64::from(c) - lo) / (hi - lo)
            } else {
                0.0
            };
            (a + (b - a) * u) as f32
        })
        .collect();
    let mut plane = resize_plane(
        &plane,
        frame.width() as usize,
        rows,
        layout.width,
        layout.height,
    );
    let (fa, fb) = layout.range;
    plane.iter_mut().for_each(|v| *v = v.clamp(fa, fb));
    if layout.channels == 1 {
        return plane;
    }
    let mut out = Vec::with_capacity(plane.len() * layout.channels);
    for _ in 0..layout.channels {
        out.extend_from_slice(&plane);
    }
    out
}

/// How a model output becomes an 8-bit image (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputMapping {
    /// The nominal output range `[a, b]`.
    pub range: (f32, f32),
    /// Per-image min-max stretch before quantising.
    pub stretch: bool,
}

/// Converts an output tensor of shape `[1, channels, height, width]` (`y` in NCHW order) to
/// an 8-bit image of `out_width × out_height` (see the module docs). Errors name `model`:
/// non-finite values ("NaN in output") or a buffer that does not match the shape.
#[allow(clippy::too_many_arguments)]
pub fn output_to_gray(
    y: &[f32],
    channels: usize,
    height: usize,
    width: usize,
    mapping: &OutputMapping,
    out_width: u32,
    out_height: u32,
    model: &Path,
) -> Result<GrayImage> {
    let model_err = |reason: String| Error::Model {
        path: model.to_path_buf(),
        reason,
    };
    let plane_len = height * width;
    if channels == 0 || plane_len == 0 || y.len() != channels * plane_len {
        return Err(model_err(format!(
            "output has {} values, its shape [1, {channels}, {height}, {width}] needs {}",
            y.len(),
            channels * plane_len
        )));
    }
    let (mut lo, mut hi, mut bad) = (f32::INFINITY, f32::NEG_INFINITY, 0usize);
    for &t in y {
        if t.is_finite() {
            lo = lo.min(t);
            hi = hi.max(t);
        } else {
            bad += 1;
        }
    }
    if bad > 0 {
        return Err(model_err(format!(
            "NaN in output: {bad} of {} values are not finite",
            y.len()
        )));
    }
    // v = (y − a)/(b − a), then with the stretch (v − m)/max(M − m, 1e-5) where m, M are the
    // extreme v; all in f64, one pass per channel.
    let (a, b) = (f64::from(mapping.range.0), f64::from(mapping.range.1));
    let to_unit = |t: f64| (t - a) / (b - a);
    let (m, d) = if mapping.stretch {
        let (m, big_m) = (to_unit(f64::from(lo)), to_unit(f64::from(hi)));
        (m, (big_m - m).max(1e-5))
    } else {
        (0.0, 1.0)
    };
    let stretch = mapping.stretch;
    let quantise = |t: f32| {
        let mut v = (to_unit(f64::from(t)) - m) / d;
        if !stretch {
            v = v.clamp(0.0, 1.0);
        }
        // ⌊255·v + 0.5⌋ clipped to [0, 255]: after the clip the value is non-negative, where
        // truncation is the floor (and much cheaper than a libm call).
        f32::from((255.0 * v + 0.5).clamp(0.0, 255.0) as u8)
    };
    let mut gray: Vec<f32> = y[..plane_len].iter().map(|&t| quantise(t)).collect();
    for c in 1..channels {
        for (g, &t) in gray.iter_mut().zip(&y[c * plane_len..(c + 1) * plane_len]) {
            *g += quantise(t);
        }
    }
    if channels > 1 {
        gray.iter_mut().for_each(|g| *g /= channels as f32);
    }
    let gray = resize_plane(
        &gray,
        width,
        height,
        out_width as usize,
        out_height as usize,
    );
    let pixels: Vec<u8> = gray
        .iter()
        .map(|&g| (g + 0.5).clamp(0.0, 255.0) as u8) // g ≥ 0: truncation is the floor
        .collect();
    GrayImage::from_raw(out_width, out_height, pixels)
        .ok_or_else(|| model_err("output image size overflow".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const RANGE: (f32, f32) = (-1.0, 1.0);

    fn layout(c: usize, h: usize, w: usize) -> InputLayout {
        InputLayout {
            channels: c,
            height: h,
            width: w,
            range: RANGE,
            top_crop: None,
        }
    }

    #[test]
    fn input_is_minmax_to_minus_one_one() {
        let f = ThermalFrame::new(3, 1, 16, vec![1000, 1500, 2000]).unwrap();
        assert_eq!(frame_to_input(&f, &layout(1, 1, 3)), vec![-1.0, 0.0, 1.0]);
        let x = frame_to_input(&f, &layout(3, 1, 3));
        assert_eq!(x, vec![-1.0, 0.0, 1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0]);
        let flat = ThermalFrame::new(2, 2, 16, vec![7; 4]).unwrap();
        assert_eq!(frame_to_input(&flat, &layout(1, 3, 5)), vec![-1.0; 15]);
        // Resized values stay inside the range.
        let big = ThermalFrame::new(
            40,
            30,
            16,
            (0..1200).map(|i| ((i * 7919) % 16384) as u16).collect(),
        )
        .unwrap();
        let x = frame_to_input(&big, &layout(1, 8, 10));
        assert_eq!(x.len(), 80);
        assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn output_mapping_stretch_quantise_and_channel_mean() {
        let m = |stretch| OutputMapping {
            range: RANGE,
            stretch,
        };
        let p = Path::new("m.onnx");
        // No stretch: (y+1)/2 · 255, rounded half up.
        let g = output_to_gray(&[-1.0, 0.0, 1.0, 2.0], 1, 1, 4, &m(false), 4, 1, p).unwrap();
        assert_eq!(g.as_raw(), &[0, 128, 255, 255]);
        // Stretch: [-0.5, 0, 0.5] → [0, 0.5, 1].
        let g = output_to_gray(&[-0.5, 0.0, 0.5], 1, 1, 3, &m(true), 3, 1, p).unwrap();
        assert_eq!(g.as_raw(), &[0, 128, 255]);
        // Flat output with stretch: all zero (torchvision's max(M − m, 1e-5)).
        let g = output_to_gray(&[0.3; 4], 1, 2, 2, &m(true), 2, 2, p).unwrap();
        assert_eq!(g.as_raw(), &[0; 4]);
        // Three channels: mean of the quantised channels.
        let y = [-1.0, -1.0, 1.0, 1.0, -1.0, 1.0];
        let g = output_to_gray(&y, 3, 1, 2, &m(false), 2, 1, p).unwrap();
        // channel values: px0 = 0,255,0 → 85; px1 = 0,255,255 → 170.
        assert_eq!(g.as_raw(), &[85, 170]);
        // Resized back to the frame's size.
        let g = output_to_gray(&[0.0; 6], 1, 2, 3, &m(false), 30, 20, p).unwrap();
        assert_eq!(g.dimensions(), (30, 20));
        assert!(g.as_raw().iter().all(|&v| v == 128));
    }

    #[test]
    fn non_finite_output_is_a_model_error() {
        let m = OutputMapping {
            range: RANGE,
            stretch: true,
        };
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let e =
                output_to_gray(&[0.0, bad], 1, 1, 2, &m, 2, 1, Path::new("bad.onnx")).unwrap_err();
            assert!(matches!(e, Error::Model { .. }));
            let msg = e.to_string();
            assert!(
                msg.contains("bad.onnx") && msg.contains("NaN in output"),
                "{msg}"
            );
        }
        let e = output_to_gray(&[0.0; 3], 1, 2, 2, &m, 2, 2, Path::new("x.onnx")).unwrap_err();
        assert!(matches!(e, Error::Model { .. }));
    }
}
