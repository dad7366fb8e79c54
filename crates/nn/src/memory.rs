//! Allocator tuning for training loops.

#[cfg(all(target_os = "linux", target_env = "gnu"))]
extern "C" {
    fn mallopt(param: i32, value: i32) -> i32;
}

/// Keeps freed buffers in glibc's heap instead of returning each large one to the kernel, so a
/// training step's activations reuse memory instead of page-faulting fresh zeroed pages every
/// step (system time 1.5 s → 0.4 s over four steps of `examples/world_model_step.rs`). Call it
/// at the start of `main`, before other threads exist. Does nothing outside Linux/glibc.
pub fn reuse_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tuning parameters (M_MMAP_MAX = -4,
    // M_TRIM_THRESHOLD = -1).
    unsafe {
        mallopt(-4, 0);
        mallopt(-1, i32::MAX);
    }
}
