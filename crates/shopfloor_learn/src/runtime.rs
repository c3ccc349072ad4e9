//! Process settings that make CPU training fast and steady on a small machine.
//!
//! - **One math thread.** candle's matmul (gemm) reads `RAYON_NUM_THREADS` on every call and
//!   otherwise uses every physical core; on a 2-core machine shared with the simulator, two
//!   math threads are up to 2.3× *slower* than one. [`init_cpu_training`] pins it to one
//!   (environment stepping has its own pool, `TrainConfig::threads`).
//! - **malloc tuning.** The update allocates and frees 0.3–1.4 MB buffers; with glibc's default
//!   thresholds they are mmapped and unmapped every time and page faults take about 20% of an
//!   update. Raising the mmap and trim thresholds keeps them in the heap (6.7 → 5.0 ms in the
//!   spike measurements).

/// Raises glibc's mmap and trim thresholds (no effect on other C libraries).
pub fn tune_malloc() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters; it is thread-safe in glibc.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

/// Threads candle's CPU math will use.
pub fn math_threads() -> usize {
    candle_core::utils::get_num_threads()
}

/// Sets candle's math threads (unless `RAYON_NUM_THREADS` is already set) and tunes malloc.
///
/// # Safety
///
/// Sets an environment variable: call it at the start of `main` (or of a command), before any
/// other thread exists that could read or write the environment.
pub unsafe fn init_cpu_training(math_threads: usize) {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: the caller guarantees no other thread touches the environment now.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", math_threads.max(1).to_string()) };
    }
    tune_malloc();
}
