//! Software prefetching: asking the processor to start loading memory that is about to be
//! read, for walks whose loads would otherwise stall on memory latency (the inverted index's
//! posting lists, the vocabulary tree's next level). The crate's one use of `_mm_prefetch`.

/// Cache line size assumed, bytes.
const LINE: usize = 64;

/// Requests the cache line holding `at` into every cache level. A hint only: it never faults,
/// whatever the address, and does nothing on targets other than x86-64.
#[inline(always)]
fn line(at: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: prefetching is a hint; it never faults and reads nothing, whatever the
        // address.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(at as *const i8) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = at;
}

/// Requests the cache lines of `items` (at most the first `max_lines` of them, counted in
/// 64-byte steps from the first byte) into every cache level. A hint only.
#[inline(always)]
pub(crate) fn slice<T>(items: &[T], max_lines: usize) {
    let ptr = items.as_ptr() as *const u8;
    let bytes = std::mem::size_of_val(items).min(max_lines * LINE);
    let mut at = 0;
    while at < bytes {
        line(ptr.wrapping_add(at));
        at += LINE;
    }
}

/// Requests every cache line that holds a byte of `items`: one per 64-byte step from the
/// first byte, and the line of the last byte (which the steps miss when `items` does not
/// start on a line boundary). A hint only; nothing for an empty slice.
#[inline(always)]
pub(crate) fn whole<T>(items: &[T]) {
    let bytes = std::mem::size_of_val(items);
    if bytes == 0 {
        return;
    }
    let ptr = items.as_ptr() as *const u8;
    let mut at = 0;
    while at < bytes {
        line(ptr.wrapping_add(at));
        at += LINE;
    }
    line(ptr.wrapping_add(bytes - 1));
}
