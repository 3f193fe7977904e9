//! Software prefetching: asking the processor to start loading memory that is about to be
//! read, for walks whose loads would otherwise stall on memory latency (the inverted index's
//! posting lists).

/// Cache line size assumed, bytes.
const LINE: usize = 64;

/// Requests the cache lines of the first `bytes` bytes at `ptr` (at most `max_lines` of them)
/// into every cache level. A hint only: it never faults and does nothing on targets other than
/// x86-64.
#[inline(always)]
pub(crate) fn lines(ptr: *const u8, bytes: usize, max_lines: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let bytes = bytes.min(max_lines * LINE);
        let mut at = 0;
        while at < bytes {
            // SAFETY: prefetching is a hint; it never faults, whatever the address.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(at) as *const i8) };
            at += LINE;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (ptr, bytes, max_lines);
}

/// [`lines`] over a slice.
#[inline(always)]
pub(crate) fn slice<T>(items: &[T], max_lines: usize) {
    lines(
        items.as_ptr() as *const u8,
        std::mem::size_of_val(items),
        max_lines,
    );
}
