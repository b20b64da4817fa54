//! glibc malloc settings for candle's allocation pattern.
//!
//! candle's CPU backend allocates a fresh `Vec` for the result of every op and frees it when
//! the graph drops it. With glibc's defaults, blocks above the (dynamic) mmap threshold are
//! mmap'd and unmapped on free, and free memory at the top of the heap is trimmed back to the
//! kernel, so every train step faults in and zeroes its activations and gradients again: in
//! `cargo bench --bench model` (paper preset, compact train step) about a third of the time was
//! kernel page-fault work (clear_page, page-table locks). Keeping blocks up to 32 MiB (glibc's
//! largest mmap threshold) in the heap and never trimming it lets the next step reuse the pages.
//! Peak memory is unchanged (the pages a step needs are resident during it anyway); freed
//! memory is kept by the process until it exits.
//!
//! The mesh-parallel workers each got a glibc arena of their own, and those arenas still gave
//! pages back (`MADV_DONTNEED`) between steps: with `-j 2` the paper-preset bench step faulted
//! in about 30 000 pages (120 MB) every step. One arena for the whole process
//! (`M_ARENA_MAX = 1`) brings that to a few hundred and the bench's peak RSS from about
//! 1.42 to 1.20 GiB (small: 0.22 to 0.19 GiB). The workers allocate a few hundred blocks per
//! op graph, not per element, so sharing the arena's lock costs nothing measurable
//! (BENCHMARKS.md).

/// Apply the settings once per process (a no-op off glibc). Process-wide, so the binary's
/// commands that run the model call it (and benches that measure them), not the library.
pub fn tune_malloc() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            // <malloc.h>: int mallopt(int param, int value)
            unsafe extern "C" {
                fn mallopt(param: std::ffi::c_int, value: std::ffi::c_int) -> std::ffi::c_int;
            }
            const M_TRIM_THRESHOLD: std::ffi::c_int = -1;
            const M_MMAP_THRESHOLD: std::ffi::c_int = -3;
            const M_ARENA_MAX: std::ffi::c_int = -8;
            // SAFETY: mallopt only changes allocator parameters; the values are in the
            // documented ranges (a failed call returns 0 and leaves the defaults).
            unsafe {
                mallopt(M_MMAP_THRESHOLD, 32 << 20);
                mallopt(M_TRIM_THRESHOLD, std::ffi::c_int::MAX);
                mallopt(M_ARENA_MAX, 1);
            }
        });
    }
}
