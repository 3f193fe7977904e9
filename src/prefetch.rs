//! Software prefetching: asking the processor to start loading memory that is about to be
//! read, for walks whose loads would otherwise stall on memory latency (the inverted index's
//! posting lists).

/// Requests the cache lines of `items` (at most the first `max_lines` of them) into every
/// cache level. A hint only: it never faults and does nothing on targets other than x86-64.
#[inline(always)]
pub(crate) fn slice<T>(items: &[T], max_lines: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        /// Cache line size assumed, bytes.
        const LINE: usize = 64;
        let ptr = items.as_ptr() as *const u8;
        let bytes = std::mem::size_of_val(items).min(max_lines * LINE);
        let mut at = 0;
        while at < bytes {
            // SAFETY: prefetching is a hint; it never faults, whatever the address.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(at) as *const i8) };
            at += LINE;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (items, max_lines);
}
