//! Benchmark: the products of one SAC layer at batch 256 on the bf16 path (`nn::tile`: Intel AMX
//! tiles, or AVX-512 BF16 vectors; every unit the CPU has) beside faer's f32 GEMM, 1 and 2 threads:
//! milliseconds per product, GFLOP/s (packing the f32 operands into bf16 included), and the largest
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

/// Milliseconds per call of `f`, the best of `repeats` rounds of 20 calls.
fn time(repeats: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..repeats)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..20 {
                f();
            }
            start.elapsed().as_secs_f64() * 1e3 / 20.0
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
        "product (M × K × N)                 threads  unit                   f32 ms  GFLOP/s  bf16 ms  GFLOP/s  speed-up  max err / Σ|a||b|"
    );
    // Cheetah + skill, D2RL 4 × 256: a hidden layer's input is 256 + 17 + 7 + 6 (critic: + action) ≈ 322.
    let shapes = [
        ("forward x·W", 256, 322, 256, false),
        ("weight grad xᵀ·dy", 322, 256, 256, true),
        ("input grad dy·Wᵀ", 256, 256, 322, false),
    ];
    for (name, m, k, n, transposed_lhs) in shapes {
        let lhs_store = if transposed_lhs { random(k, m, 1) } else { random(m, k, 1) };
        let lhs: MatRef<'_, f32> = if transposed_lhs { lhs_store.view().transpose() } else { lhs_store.view() };
        let rhs = random(k, n, 2);
        let flops = 2.0 * (m * k * n) as f64;
        for (threads, unit) in [1, 2].into_iter().flat_map(|t| tile::units().into_iter().map(move |u| (t, u))) {
            let par = if threads == 1 { Par::Seq } else { Par::rayon(2) };
            let mut exact = Matrix::zeros(m, n);
            let mut tiled = Matrix::zeros(m, n);
            let f32_ms = pool.install(|| time(repeats, || gemm(exact.view_mut(), false, lhs, rhs.view(), par)));
            let bf16_ms = pool.install(|| {
                time(repeats, || assert!(tile::gemm_bf16_on(unit, tiled.view_mut(), false, lhs, rhs.view(), threads)))
            });
            let mut worst = 0.0f64;
            for j in 0..n {
                for i in 0..m {
                    let scale: f64 = (0..k).map(|q| (f64::from(lhs[(i, q)]) * f64::from(rhs.get(q, j))).abs()).sum();
                    worst = worst.max((f64::from(tiled.get(i, j)) - f64::from(exact.get(i, j))).abs() / scale);
                }
            }
            println!(
                "{name:<20} {m:>4} × {k:>3} × {n:>3}  {threads:>7}  {:<21}  {f32_ms:>6.3}  {:>7.0}  {bf16_ms:>7.3}  {:>7.0}  {:>7.1}×  {worst:.1e}",
                unit.name(),
                flops / f32_ms / 1e6,
                flops / bf16_ms / 1e6,
                f32_ms / bf16_ms
            );
        }
    }
}
