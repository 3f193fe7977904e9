//! The study's frame cache: decoded frames kept in memory while they fit the memory budget,
//! otherwise decoded again each time a row uses them.

use std::borrow::Cow;

use rayon::prelude::*;

use crate::dataset::FrameRef;
use crate::error::Result;
use crate::frame::ThermalFrame;
use crate::pipeline::FrameSource;
use crate::progress::StageCounter;

/// Decoded frames, or their references when they do not fit the memory budget.
pub(super) enum Frames<'a> {
    InMemory(Vec<ThermalFrame>),
    OnDisk(&'a [FrameRef]),
}

impl FrameSource for Frames<'_> {
    fn len(&self) -> usize {
        match self {
            Frames::InMemory(v) => v.len(),
            Frames::OnDisk(v) => v.len(),
        }
    }

    /// Frame `i` (decoded now when the frames are on disk).
    fn frame(&self, i: usize) -> Result<Cow<'_, ThermalFrame>> {
        match self {
            Frames::InMemory(v) => Ok(Cow::Borrowed(&v[i])),
            Frames::OnDisk(v) => Ok(Cow::Owned(v[i].load()?)),
        }
    }
}

/// Decodes `refs` if their estimated size (the first frame's size × count) fits `budget`
/// (which it then reduces), else leaves them on disk.
pub(super) fn load_frames<'a>(
    refs: &'a [FrameRef],
    budget: &mut u64,
    counter: &StageCounter<'_>,
) -> Result<Frames<'a>> {
    let Some(first) = refs.first() else {
        return Ok(Frames::InMemory(Vec::new()));
    };
    let f0 = first.load()?;
    let estimate = (f0.counts().len() as u64 * 2 + 64) * refs.len() as u64;
    if estimate > *budget {
        counter.add(refs.len() as u64);
        return Ok(Frames::OnDisk(refs));
    }
    *budget -= estimate;
    counter.add(1);
    let mut frames = vec![f0];
    frames.extend(
        refs[1..]
            .par_iter()
            .map(|r| {
                let f = r.load();
                counter.add(1);
                f
            })
            .collect::<Result<Vec<_>>>()?,
    );
    Ok(Frames::InMemory(frames))
}
