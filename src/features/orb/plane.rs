//! An 8-bit image stored with a border on every side, the layout every pyramid level uses.
//!
//! OpenCV's ORB keeps each level inside a larger buffer and fills the margin with
//! `copyMakeBorder(.., BORDER_REFLECT_101)`, so that filters and samplers near the edge read
//! mirrored pixels instead of going out of bounds. [`Plane`] is that buffer: pixel `(x, y)` of
//! the `width × height` interior lives at `data[(y + border) · stride + x + border]`, and
//! [`fill_border_reflect101`](Plane::fill_border_reflect101) writes the margin.

/// Bytes kept after the last row so that 32-byte vector loads that start inside the buffer
/// never leave it.
const TAIL_SLACK: usize = 64;

/// Index of `p` after BORDER_REFLECT_101 extrapolation into `0..len` (`len > 0`): the edge
/// pixel is not repeated, `-1 → 1`, `len → len - 2`; reflection repeats until the index is
/// inside (OpenCV's `borderInterpolate`), and a one-pixel line maps everything to 0.
#[inline]
pub(crate) fn reflect101(mut p: isize, len: usize) -> usize {
    let n = len as isize;
    if n == 1 {
        return 0;
    }
    while p < 0 || p >= n {
        if p < 0 {
            p = -p;
        } else {
            p = 2 * n - 2 - p;
        }
    }
    p as usize
}

/// A bordered 8-bit image; see the module documentation for the layout.
///
/// The fields are private so that one invariant holds for every `Plane`, which the vector
/// kernels' bound checks ([`holds`](Self::holds)) build on: `stride = width + 2·border` and
/// `data.len() = stride · (height + 2·border) + 64` (only [`reshape`](Self::reshape) sets the
/// geometry, and the pixels are reachable only as slices of fixed length).
#[derive(Clone, Debug, Default)]
pub(crate) struct Plane {
    /// Interior width in pixels.
    width: usize,
    /// Interior height in pixels.
    height: usize,
    /// Margin on each side in pixels.
    border: usize,
    /// Distance in bytes between vertically adjacent pixels.
    stride: usize,
    /// The whole buffer, margins and tail slack included.
    data: Vec<u8>,
}

impl Plane {
    /// Interior width in pixels.
    #[inline(always)]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Interior height in pixels.
    #[inline(always)]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Margin on each side in pixels.
    #[inline(always)]
    pub fn border(&self) -> usize {
        self.border
    }

    /// Distance in bytes between vertically adjacent pixels (`width + 2·border`).
    #[inline(always)]
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The whole buffer, margins and tail slack included.
    #[inline(always)]
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The whole buffer, mutably (its length, hence the geometry, cannot change through it).
    #[inline(always)]
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// Whether every buffer index from `index(x − left, y − up)` through
    /// `index(x + right, y + down)` (inclusive) lies in [`data`](Self::data): the check a vector
    /// kernel makes once before it reads the rectangle `x − left ..= x + right`,
    /// `y − up ..= y + down` around `(x, y)` with unchecked loads (which reach every address in
    /// that range and no other, as buffer indices are linear in `x` and `y`). Computed without
    /// overflow for any arguments.
    #[inline]
    pub fn holds(
        &self,
        x: usize,
        y: usize,
        left: usize,
        up: usize,
        right: usize,
        down: usize,
    ) -> bool {
        let (Some(cx), Some(cy)) = (x.checked_add(self.border), y.checked_add(self.border)) else {
            return false;
        };
        cx >= left
            && cy >= up
            && cy
                .checked_add(down)
                .and_then(|row| row.checked_mul(self.stride))
                .and_then(|i| i.checked_add(cx))
                .and_then(|i| i.checked_add(right))
                .is_some_and(|i| i < self.data.len())
    }

    /// Sets the geometry, reusing the allocation; the contents are unspecified afterwards.
    pub fn reshape(&mut self, width: usize, height: usize, border: usize) {
        self.width = width;
        self.height = height;
        self.border = border;
        self.stride = width + 2 * border;
        let len = self.stride * (height + 2 * border) + TAIL_SLACK;
        self.data.resize(len, 0);
    }

    /// Buffer index of interior pixel `(x, y)`; `x` and `y` may reach into the margin.
    #[inline(always)]
    pub fn index(&self, x: isize, y: isize) -> usize {
        ((y + self.border as isize) * self.stride as isize + x + self.border as isize) as usize
    }

    /// The interior pixels of row `y`.
    #[cfg(test)]
    pub fn row(&self, y: usize) -> &[u8] {
        let start = self.index(0, y as isize);
        &self.data[start..start + self.width]
    }

    /// Pixel `(x, y)`; the coordinates may reach into the margin.
    #[cfg(test)]
    pub fn at(&self, x: isize, y: isize) -> u8 {
        self.data[self.index(x, y)]
    }

    /// Copies a tightly packed `width × height` image into the interior and fills `reach`
    /// pixels of the margin (see [`fill_border_reflect101`](Self::fill_border_reflect101)).
    pub fn load(
        &mut self,
        pixels: &[u8],
        width: usize,
        height: usize,
        border: usize,
        reach: usize,
    ) {
        self.reshape(width, height, border);
        for (y, src) in pixels.chunks_exact(width).take(height).enumerate() {
            let start = self.index(0, y as isize);
            self.data[start..start + width].copy_from_slice(src);
        }
        self.fill_border_reflect101(reach);
    }

    /// Fills the innermost `reach` pixels of the margin (at most the whole margin) by
    /// BORDER_REFLECT_101 extrapolation of the interior (`copyMakeBorder(..,
    /// BORDER_REFLECT_101)`); the rest of the margin keeps whatever it held. A no-op on an
    /// empty plane.
    pub fn fill_border_reflect101(&mut self, reach: usize) {
        let (w, h, stride) = (self.width, self.height, self.stride);
        let r = reach.min(self.border);
        if w == 0 || h == 0 || r == 0 {
            return;
        }
        let b = self.border;
        let left: Vec<usize> = (1..=r).map(|i| reflect101(-(i as isize), w)).collect();
        let right: Vec<usize> = (1..=r)
            .map(|i| reflect101((w - 1 + i) as isize, w))
            .collect();
        for y in 0..h {
            let row = (y + b) * stride + b;
            for i in 0..r {
                self.data[row - 1 - i] = self.data[row + left[i]];
                self.data[row + w + i] = self.data[row + right[i]];
            }
        }
        // Top and bottom margins: the filled part of whole rows.
        let span = w + 2 * r;
        for i in 1..=r {
            let top = reflect101(-(i as isize), h);
            let bottom = reflect101((h - 1 + i) as isize, h);
            let from = |row: usize| (row + b) * stride + b - r;
            self.data
                .copy_within(from(top)..from(top) + span, from(0) - i * stride);
            self.data
                .copy_within(from(bottom)..from(bottom) + span, from(h - 1) + i * stride);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv_border_interpolate() {
        assert_eq!(reflect101(-1, 5), 1);
        assert_eq!(reflect101(-4, 5), 4);
        assert_eq!(reflect101(5, 5), 3);
        assert_eq!(reflect101(8, 5), 0);
        // Repeated reflection for margins wider than the line: -6 → 6 → 2.
        assert_eq!(reflect101(-6, 5), 2);
        assert_eq!(reflect101(-3, 2), 1);
        assert_eq!(reflect101(7, 1), 0);
        for p in -40..40 {
            assert!(reflect101(p, 3) < 3);
        }
    }

    #[test]
    fn border_mirrors_without_repeating_the_edge() {
        let pixels: Vec<u8> = (0..12).collect(); // 4 × 3
        let mut plane = Plane::default();
        plane.load(&pixels, 4, 3, 2, 2);
        assert_eq!(plane.at(0, 0), 0);
        assert_eq!(plane.at(-1, 0), 1);
        assert_eq!(plane.at(-2, 0), 2);
        assert_eq!(plane.at(4, 0), 2);
        assert_eq!(plane.at(5, 1), 5);
        assert_eq!(plane.at(0, -1), 4);
        assert_eq!(plane.at(-1, -1), 5);
        assert_eq!(plane.at(3, 4), 3);
        assert_eq!(plane.row(2), &[8, 9, 10, 11]);
    }

    #[test]
    fn one_pixel_plane_replicates() {
        let mut plane = Plane::default();
        plane.load(&[7], 1, 1, 3, 3);
        for y in -3..=3 {
            for x in -3..=3 {
                assert_eq!(plane.at(x, y), 7);
            }
        }
    }
}
