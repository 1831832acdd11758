//! The C allocator's settings for training: keep freed memory for the next step.
//!
//! A training step allocates and frees the same few hundred tensors every step, several of
//! them tens of megabytes. glibc serves blocks above its mmap threshold (at most 32 MB) with
//! fresh mappings and unmaps them on free, and hands the top of its heap back to the system
//! when more than the trim threshold is free, so every step page-faulted and zero-filled
//! the same memory again: about a tenth of a step at batch 256. With mappings off and
//! trimming out of reach, freed blocks stay in the heap and are reused (the process keeps its
//! peak footprint, which a trainer reaches in its first step anyway).

/// Tells glibc's malloc to serve every block from its heap and never shrink it. Only the
/// training commands call it; elsewhere the defaults stay.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters, takes plain integers and may be
    // called at any time; it is called before any training thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
