//! [`FrameSource`]: an indexed collection of thermal frames a [`Pipeline`](super::Pipeline)
//! describes in parallel, decoded up front (`[ThermalFrame]`) or on demand (`[PathBuf]`, or
//! [`ImageFiles`] for another pixel limit than the decoder's default).

use std::borrow::Cow;
use std::path::PathBuf;

use crate::error::Result;
use crate::frame::ThermalFrame;

/// Frames `0..len()`, each available by index from any thread.
pub trait FrameSource: Sync {
    /// Number of frames.
    fn len(&self) -> usize;

    /// True when there is no frame.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `i` (`i < len()`), decoded now if the source holds files. Errors are the
    /// decoder's ([`ThermalFrame::load`]).
    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>>;
}

impl FrameSource for [ThermalFrame] {
    fn len(&self) -> usize {
        <[ThermalFrame]>::len(self)
    }

    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>> {
        Ok(Cow::Borrowed(&self[i]))
    }
}

impl FrameSource for [&ThermalFrame] {
    fn len(&self) -> usize {
        <[&ThermalFrame]>::len(self)
    }

    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>> {
        Ok(Cow::Borrowed(self[i]))
    }
}

/// Image files, decoded when described (so only the frames in flight are in memory).
impl FrameSource for [PathBuf] {
    fn len(&self) -> usize {
        <[PathBuf]>::len(self)
    }

    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>> {
        ThermalFrame::load(&self[i]).map(Cow::Owned)
    }
}

/// Image files decoded on demand with a pixel limit of `max_pixels` (width × height) instead
/// of [`DEFAULT_MAX_PIXELS`](crate::frame::DEFAULT_MAX_PIXELS); see
/// [`ThermalFrame::load_limited`].
#[derive(Clone, Copy, Debug)]
pub struct ImageFiles<'a> {
    /// The files.
    pub paths: &'a [PathBuf],
    /// The largest image accepted, in pixels.
    pub max_pixels: u64,
}

impl FrameSource for ImageFiles<'_> {
    fn len(&self) -> usize {
        self.paths.len()
    }

    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>> {
        ThermalFrame::load_limited(&self.paths[i], self.max_pixels).map(Cow::Owned)
    }
}
