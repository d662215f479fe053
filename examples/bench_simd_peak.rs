//! Benchmark: the multiply-add peak of one core in each arithmetic this crate could use on an x86 CPU
//! without matrix tiles: f32 FMA on 256-bit vectors (AVX2, what faer's kernels run here), f32 FMA on
//! 512-bit vectors (AVX-512F), and bf16 dot products into f32 (AVX-512 BF16's `vdpbf16ps`, 32
//! multiply-adds per instruction). What a bf16 path without tiles would give is bounded by the ratio
//! of the last to the first (docs/machine-time.md "Without tiles: AVX-512 and BF16").
//!
//! Each loop keeps 12 independent accumulators in registers and touches no memory, so it measures
//! the execution units alone; a GEMM reaches some fraction of this.
//!
//! Run with `cargo run --release --example bench_simd_peak [-- iterations-in-millions]`; it exits 2
//! on a CPU that lacks AVX2 and FMA, and skips (saying so) the AVX-512 rows a CPU lacks.

use std::time::Instant;

fn main() {
    let millions: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let iterations = millions * 1_000_000 / 12;
    #[cfg(target_arch = "x86_64")]
    {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("bench_simd_peak: this CPU has no AVX2 + FMA; nothing to measure");
            std::process::exit(2);
        }
        println!("one core, 12 independent accumulators, {millions} M instructions per row");
        println!("| arithmetic | instruction | multiply-adds per instruction | GFLOP/s |");
        println!("|---|---|---|---|");
        let row = |name: &str, instruction: &str, macs: u64, seconds: f64| {
            let gflops = 2.0 * (macs * iterations * 12) as f64 / seconds / 1e9;
            println!("| {name} | {instruction} | {macs} | {gflops:.1} |");
            gflops
        };
        // SAFETY (all three): each is called only after its target features were detected.
        let avx2 = row("f32", "vfmadd231ps ymm (AVX2 + FMA)", 8, unsafe { x86::fma_256(iterations) });
        if is_x86_feature_detected!("avx512f") {
            let avx512 = row("f32", "vfmadd231ps zmm (AVX-512F)", 16, unsafe { x86::fma_512(iterations) });
            println!("AVX-512F f32 / AVX2 f32: {:.2}×", avx512 / avx2);
        } else {
            println!("no AVX-512F on this CPU: no 512-bit f32 row");
        }
        if is_x86_feature_detected!("avx512bf16") {
            let bf16 = row("bf16 → f32", "vdpbf16ps zmm (AVX-512 BF16)", 32, unsafe { x86::dpbf16_512(iterations) });
            println!("AVX-512 BF16 / AVX2 f32: {:.2}× (the bound on a bf16 path without tiles here)", bf16 / avx2);
        } else {
            println!("no AVX-512 BF16 on this CPU: no bf16 row (bf16 here needs AMX tiles, nn::tile)");
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = iterations;
        eprintln!("bench_simd_peak: x86-64 only");
        std::process::exit(2);
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Instant;
    use std::arch::x86_64::*;

    /// A function `$name(n) -> seconds` that runs `n` rounds of 12 independent `$step`s on
    /// accumulators made by `$splat(1.0)`, with the two operands `$a` and `$b`, compiled for
    /// `$features`; the accumulators are summed with `$add` afterwards so that none is optimized away.
    macro_rules! peak_loop {
        ($(#[$doc:meta])* $name:ident, $features:literal, $splat:ident, $add:ident, $step:ident, $a:expr, $b:expr) => {
            $(#[$doc])*
            #[target_feature(enable = $features)]
            pub unsafe fn $name(n: u64) -> f64 {
                let (a, b) = ($a, $b);
                let mut acc = [$splat(1.0); 12];
                let t = Instant::now();
                for _ in 0..n {
                    for x in acc.iter_mut() {
                        *x = $step(*x, a, b);
                    }
                }
                let seconds = t.elapsed().as_secs_f64();
                std::hint::black_box(acc.iter().fold($splat(0.0), |s, x| $add(s, *x)));
                seconds
            }
        };
    }

    peak_loop!(
        /// f32 FMAs on 256-bit vectors.
        fma_256, "avx2,fma", _mm256_set1_ps, _mm256_add_ps, _mm256_fmadd_ps,
        _mm256_set1_ps(0.999_9), _mm256_set1_ps(1e-7)
    );
    peak_loop!(
        /// f32 FMAs on 512-bit vectors.
        fma_512, "avx512f", _mm512_set1_ps, _mm512_add_ps, _mm512_fmadd_ps,
        _mm512_set1_ps(0.999_9), _mm512_set1_ps(1e-7)
    );
    peak_loop!(
        /// bf16 pair dot products (`vdpbf16ps`: 32 bf16 multiply-adds into 16 f32 lanes each).
        dpbf16_512, "avx512f,avx512bf16", _mm512_set1_ps, _mm512_add_ps, _mm512_dpbf16_ps,
        _mm512_cvtne2ps_pbh(_mm512_set1_ps(0.5), _mm512_set1_ps(0.25)),
        _mm512_cvtne2ps_pbh(_mm512_set1_ps(1e-3), _mm512_set1_ps(2e-3))
    );
}
