//! Threads that compute: the optimiser, the simulated rigs.
//!
//! A new thread starts with a copy of its creator's SIMD register state (Linux copies it at
//! `clone`). When the creator has used 256-bit AVX registers without clearing their upper halves
//! ("dirty upper state"), every SSE instruction of the new thread pays for it: the numerics here
//! are built for baseline x86-64, that is SSE, and the whole thread runs slower, libm included.
//! Measured: the console's row-1 solve took 2.1 s of CPU against 1.4 s for the identical solve
//! headless (the same 138 iterations, 1801 forward and 1545 adjoint passes, the same optimum to
//! the last bit), and 1.44–1.69 s once its thread began with `VZEROUPPER`. The console's thread
//! draws, which is where the state gets dirty; headless runs spawn from a clean thread.
//!
//! [`spawn`] names the thread and clears the state first; every thread that runs the models
//! or the optimiser starts through it (threads they spawn in turn inherit the clean state).

use std::thread::{Builder, JoinHandle};

/// Start a named compute thread with a clean SIMD state.
pub fn spawn<F, T>(name: &str, f: F) -> std::io::Result<JoinHandle<T>>
where
    F: FnOnce() -> T + Send + 'static,
    T: Send + 'static,
{
    Builder::new().name(name.into()).spawn(move || {
        clear_upper_simd_state();
        f()
    })
}

/// `VZEROUPPER` when the CPU has AVX (nothing elsewhere): the upper halves of the YMM registers
/// are cleared, so this thread's SSE code runs without the dirty-state penalty.
pub fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (checked above), the intrinsic's only requirement; the
        // compiler treats it as clobbering the upper halves, so no value is kept there across it.
        unsafe { std::arch::x86_64::_mm256_zeroupper() };
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_compute_thread_is_named_and_returns_its_result() {
        let h = super::spawn("compute-test", || {
            (std::thread::current().name().map(str::to_string), 6 * 7)
        })
        .unwrap();
        assert_eq!(h.join().unwrap(), (Some("compute-test".to_string()), 42));
    }
}
