//! A hint to the memory system that data will be read soon, where the target
//! has one (x86-64's PREFETCHT0, stable in `core::arch`); elsewhere, and under
//! Miri, nothing. It changes no result, only when a later load finds its cache
//! line.

/// Asks for the cache line holding `*p` to be fetched into every cache level.
/// Any pointer will do: nothing is read through it.
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(all(target_arch = "x86_64", not(miri)))]
    // SAFETY: PREFETCHT0 reads nothing architecturally and cannot fault,
    // whatever the address; SSE is part of every x86-64 target.
    unsafe {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
    }
    #[cfg(not(all(target_arch = "x86_64", not(miri))))]
    let _ = p;
}
