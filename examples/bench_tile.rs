//! Benchmark: the products of one SAC layer at batch 256, and acting's at batch 1, on the bf16 path (`nn::tile`: Intel AMX
//! tiles, or AVX-512 BF16 vectors; every unit the CPU has) beside faer's f32 GEMM, 1 and 2 threads:
//! microseconds per product, GFLOP/s (packing the f32 operands into bf16 included), and the largest
//! error against the exact f32 product relative to Σ|a||b|.
//!
//! `cargo run --release --example bench_tile [-- repeats]`. On a CPU with neither unit it says so.

use std::time::Instant;

use cmsprl::nn::{Matrix, gemm, tile};
use faer::{MatRef, Par};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random(rows: usize, cols: usize, seed: u64) -> Matrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Matrix::from_col_major(rows, cols, (0..rows * cols).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect())
}

/// Microseconds per call of `f`, the best of `repeats` rounds of `calls` calls.
fn time(repeats: usize, calls: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..repeats)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..calls {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / calls as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    if let Err(why) = cmsprl::nn::Precision::Bf16.check_available() {
        eprintln!("bench_tile: the bf16 path {why}; the networks use faer's f32 products here");
        std::process::exit(2);
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    println!(
        "product (M × K × N)                 threads  unit                   f32 µs  GFLOP/s  bf16 µs  GFLOP/s  speed-up  max err / Σ|a||b|"
    );
    // Cheetah + skill, D2RL 4 × 256: a hidden layer's input is 256 + 17 + 7 + 6 (critic: + action) ≈ 322.
    let shapes = [
        ("forward x·W", 256, 322, 256, false),
        ("weight grad xᵀ·dy", 322, 256, 256, true),
        ("input grad dy·Wᵀ", 256, 256, 322, false),
        // Acting on one observation: the same layer, and the controller's first layer (docs/machine-time.md).
        ("acting x·W", 1, 322, 256, false),
        ("acting x·W", 1, 66, 128, false),
    ];
    for (name, m, k, n, transposed_lhs) in shapes {
        let lhs_store = if transposed_lhs { random(k, m, 1) } else { random(m, k, 1) };
        let lhs: MatRef<'_, f32> = if transposed_lhs { lhs_store.view().transpose() } else { lhs_store.view() };
        let rhs = random(k, n, 2);
        let flops = 2.0 * (m * k * n) as f64;
        let calls = if m == 1 { 2000 } else { 20 };
        for (threads, unit) in [1, 2].into_iter().flat_map(|t| tile::units().into_iter().map(move |u| (t, u))) {
            let par = if threads == 1 { Par::Seq } else { Par::rayon(2) };
            let mut exact = Matrix::zeros(m, n);
            let mut tiled = Matrix::zeros(m, n);
            let f32_us = pool.install(|| time(repeats, calls, || gemm(exact.view_mut(), false, lhs, rhs.view(), par)));
            let bf16_us = pool.install(|| {
                time(repeats, calls, || assert!(tile::gemm_bf16_on(unit, tiled.view_mut(), false, lhs, rhs.view(), threads)))
            });
            let mut worst = 0.0f64;
            for j in 0..n {
                for i in 0..m {
                    let scale: f64 = (0..k).map(|q| (f64::from(lhs[(i, q)]) * f64::from(rhs.get(q, j))).abs()).sum();
                    worst = worst.max((f64::from(tiled.get(i, j)) - f64::from(exact.get(i, j))).abs() / scale);
                }
            }
            println!(
                "{name:<20} {m:>4} × {k:>3} × {n:>3}  {threads:>7}  {:<21}  {f32_us:>6.1}  {:>7.0}  {bf16_us:>7.1}  {:>7.0}  {:>7.1}×  {worst:.1e}",
                unit.name(),
                flops / f32_us / 1e3,
                flops / bf16_us / 1e3,
                f32_us / bf16_us
            );
        }
    }
}
