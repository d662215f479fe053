//! Element-wise loops compiled for the vector units the CPU has, chosen at run time.
//!
//! The crate builds for the x86-64 baseline (SSE2), so the loops it writes itself (Adam, ReLU and
//! the bias pass, the replay gather) would run 4 lanes wide on a CPU with 8 or 16; faer's products
//! pick their own kernels at run time. [`vectorized`] runs a closure inside a function compiled with
//! AVX-512F (16 lanes) or AVX2 (8 lanes), whichever the CPU has, so that LLVM vectorizes the inlined
//! loop for it. Results are bit for bit the same either way: these loops only add, multiply, divide,
//! take square roots and select, each rounded once per element whatever the vector width (Rust never
//! fuses a multiply and an add by itself).

/// Runs `f`, compiled for AVX-512F or AVX2 on a CPU that has it (see the module comment); the plain
/// build elsewhere. Mark what `f` calls `#[inline(always)]`, and a closure with a large body too
/// (`vectorized(#[inline(always)] || …)`): one the inliner finds too large is called instead, and
/// then runs in the plain build (the policy head's did).
#[inline(always)]
pub fn vectorized<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F, the feature `avx512` is compiled with (and those it implies).
            return unsafe { avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, the feature `avx2` is compiled with (and those it implies).
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vectorized_loop_gives_the_plain_loops_bits() {
        let x: Vec<f32> = (0..1031).map(|i| ((i as f32) * 0.37).sin() * 1e3).collect();
        let body = |x: &[f32]| x.iter().map(|v| (v.abs().sqrt() / (v * v + 1e-3)) * 0.999).collect::<Vec<f32>>();
        let fast = vectorized(|| body(&x));
        let plain = body(&x);
        assert!(fast.iter().zip(&plain).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
