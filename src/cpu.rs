//! One fact about the processors the console runs on that the numerics must respect.
//!
//! faer's kernels (SVD, Cholesky, eigendecomposition, matrix products) pick AVX2/AVX-512 code at
//! run time and can return with the upper halves of the vector registers still in use. The rest
//! of swinglab is plain SSE2 code (the default x86-64 target), and on Intel cores SSE code that
//! runs while that upper state is dirty is slowed down until something clears it: measured on
//! the 2-core Xeon (AVX-512) build machine, one 801×40 faer product made every later Lᵖ solve of
//! Table 2 row 1 in the same process take 2.2 s instead of 1.1–1.3 s, and the whole table in
//! `swinglab bench` (which runs after an exact solve) 19 s instead of 11 s. `vzeroupper` after
//! each faer call clears it. swinglab's own AVX2 kernels ([`wide!`]: the t-major products of
//! `pitch/solver/linalg.rs`, the pointwise Jacobian's transpose product of `pitch/ocp.rs`) need
//! no call: LLVM ends every function compiled for AVX with `vzeroupper` before it returns to
//! SSE2 code.

/// Clear the upper halves of the vector registers (`vzeroupper`) after a faer kernel, so the
/// scalar code that follows runs at full speed (see the module docs). No-op on processors
/// without AVX and on other architectures.
#[inline]
pub fn after_vector_kernels() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX is present, so the instruction exists; it changes only bits 128 and up of
        // the vector registers, which the SSE2 code that calls this never holds values in,
        // and the caller-saved registers are declared clobbered all the same.
        unsafe {
            std::arch::asm!(
                "vzeroupper",
                clobber_abi("C"),
                options(nomem, nostack, preserves_flags)
            );
        }
    }
}

/// Run `$body($args)` compiled for AVX2 when the processor has it, else as the default SSE2
/// code. Only the width of the vector instructions differs: Rust never fuses a multiply and an
/// add, and each kernel keeps every sum in its order, so both give the same numbers bit for bit
/// (the tests of each kernel compare both). LLVM clears the upper register halves
/// (`vzeroupper`) when the AVX2 function returns (see the module docs).
macro_rules! wide {
    ($body:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {{
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            // SAFETY: the processor has AVX2 (checked above).
            return unsafe { avx2($($arg),*) };
        }
        $body($($arg),*)
    }};
}
pub(crate) use wide;
