//! [`FrameSource`]: an indexed collection of thermal frames a [`Pipeline`](super::Pipeline)
//! describes in parallel, decoded up front (`[ThermalFrame]`) or on demand (`[PathBuf]`).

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
