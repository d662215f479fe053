//! Benchmark: milliseconds per full SAC update (critic + targets + actor + α) at the paper's sizes
//! (D2RL 4 × 256) and at the `default` preset's (4 × 128, what every grid runs), with 1 and 2
//! threads, in f32 and (where the CPU has AMX tiles or AVX-512 BF16) bf16, and the GFLOP/s achieved beside a raw faer
//! GEMM of a hidden layer's size (batch 256 × (width + 66) × width: 256 × 322 × 256, 256 × 194 × 128).
//! On two threads the share is given twice: of faer's product split over both threads (the raw rate
//! at that size on those threads), and of one single-thread product per thread side by side, what the
//! cores do when no product is split (see `bench_gemm`).
//!
//! Run with `cargo run --release --example bench_sac [-- updates [cheetah|humanoid [threads [f32|bf16 [256|128]]]]]`.
//!
//! `bench_sac -- --checkpoint DIR [updates [threads]]` times updates on a saved SAC agent and its
//! replay buffer instead (a `train-sac` run's or a task baseline's `checkpoint/`): deep into a run
//! the numbers an update meets differ from fresh networks' (e.g. Adam moments decayed near zero).

use std::time::Instant;

use cmsprl::nn::{Matrix, Mlp, Precision, gemm, tile};
use cmsprl::rl::{ReplayBuffer, Sac, SacConfig, Transition};
use faer::Par;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Multiply-adds per sample of one SAC update, counted layer by layer: forward and weight-gradient
/// products are `in · out`; data gradients skip the repeated D2RL input except the action columns
/// the actor needs from the critics.
fn macs_per_sample(actor: &Mlp, critic: &Mlp, action_dim: usize) -> f64 {
    let fwd = |n: &Mlp| n.macs_per_sample() as f64;
    let d_hidden = |n: &Mlp| n.layers().windows(2).map(|w| (w[0].out_dim * w[1].out_dim) as f64).sum::<f64>();
    let d_action =
        |n: &Mlp| n.layers()[..n.layers().len() - 1].iter().map(|l| (l.out_dim * action_dim) as f64).sum::<f64>();
    // target: actor fwd(s′) + 2 target critics; critic step: 2 × (fwd + weight grad + data grad);
    // actor step: actor fwd(s) + 2 critics fwd + 2 critics data grad (hidden + action) + actor backward.
    let actor_side = 2.0 * fwd(actor) + fwd(actor) + d_hidden(actor);
    let critic_side = 2.0 * fwd(critic)
        + 2.0 * (2.0 * fwd(critic) + d_hidden(critic))
        + 2.0 * fwd(critic)
        + 2.0 * (d_hidden(critic) + d_action(critic));
    actor_side + critic_side
}

fn bench_update(
    obs_dim: usize,
    action_dim: usize,
    width: usize,
    threads: usize,
    updates: usize,
    precision: Precision,
) -> (f64, f64) {
    let config = SacConfig { precision, hidden_width: width, ..SacConfig::default() };
    let mut sac = Sac::new(obs_dim, action_dim, config.clone(), 0).expect("config");
    sac.set_threads(threads);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut replay = ReplayBuffer::new(10_000, obs_dim, action_dim, 0).expect("replay");
    let mut obs = vec![0.0f32; obs_dim];
    let mut next = vec![0.0f32; obs_dim];
    let mut act = vec![0.0f32; action_dim];
    for _ in 0..10_000 {
        obs.iter_mut().chain(next.iter_mut()).for_each(|v| *v = rng.random::<f32>() * 2.0 - 1.0);
        act.iter_mut().for_each(|v| *v = rng.random::<f32>() * 2.0 - 1.0);
        let t = Transition {
            obs: &obs,
            action: &act,
            reward: rng.random(),
            next_obs: &next,
            terminated: false,
            extra: &[],
        };
        replay.push(&t).expect("push");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    // As training runs its updates: the second worker kept awake between joins.
    let ms = cmsprl::nn::install_awake(&pool, 0, || {
        for _ in 0..5 {
            sac.update(&replay).expect("update");
        }
        // The median of five timed blocks: a shared 2-core machine has bursts of other load.
        let block = updates.div_ceil(5);
        let mut ms: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..block {
                    sac.update(&replay).expect("update");
                }
                t.elapsed().as_secs_f64() * 1e3 / block as f64
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        ms[2]
    });
    let flops = 2.0 * config.batch_size as f64 * macs_per_sample(sac.actor_net(), sac.critic_net(), action_dim);
    (ms, flops / (ms * 1e-3) / 1e9)
}

/// GFLOP/s of faer's f32 GEMM at a D2RL hidden layer's size for `width` units and the Cheetah + skill
/// input (66): batch 256 × (width + 66) × width, on `threads` threads, two ways: one product split by
/// faer over the threads, and one single-thread product per thread side by side (how the two-thread
/// update uses two cores: it runs products beside each other, never splits one). Each is the best of
/// 7 timed blocks. At `default` sizes a split product is a few microseconds, and waking the second
/// thread for it costs as much, so the split rate swings with the machine's load.
fn bench_gemm(width: usize, threads: usize) -> (f64, f64) {
    let (m, k, n) = (256, width + 66, width);
    let a = Matrix::from_col_major(m, k, (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect());
    let b = Matrix::from_col_major(k, n, (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect());
    let flops = 2.0 * (m * k * n) as f64;
    let reps = 100;
    let best_of_7 = |block: &mut dyn FnMut()| {
        block();
        (0..7)
            .map(|_| {
                let t = Instant::now();
                block();
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let par = if threads > 1 { Par::rayon(threads) } else { Par::Seq };
    let mut c = Matrix::zeros(m, n);
    let split = pool.install(|| {
        best_of_7(&mut || {
            for _ in 0..reps {
                gemm(c.view_mut(), false, a.view(), b.view(), par);
            }
        })
    });
    let mut outs: Vec<Matrix> = (0..threads).map(|_| Matrix::zeros(m, n)).collect();
    let side_by_side = pool.install(|| {
        best_of_7(&mut || {
            use rayon::prelude::*;
            outs.par_iter_mut().for_each(|c| {
                for _ in 0..reps {
                    gemm(c.view_mut(), false, a.view(), b.view(), Par::Seq);
                }
            });
        })
    });
    (flops * reps as f64 / split / 1e9, flops * (reps * threads) as f64 / side_by_side / 1e9)
}

/// Median ms per update, over 5 blocks, of the agent and replay buffer saved in `dir` (D2RL or,
/// for a task baseline's checkpoint, two-tower networks).
fn bench_checkpoint(dir: &std::path::Path, updates: usize, threads: usize) {
    let manifest = cmsprl::rl::checkpoint::read_manifest(dir).expect("a SAC checkpoint");
    let two_tower = manifest.config.get("towers").is_some_and(|t| !t.is_null());
    let ms = if two_tower {
        time_checkpoint::<cmsprl::nn::TwoTower>(dir, updates, threads)
    } else {
        time_checkpoint::<Mlp>(dir, updates, threads)
    };
    println!(
        "{}: {} networks at {} updates, {threads} threads: {:.2} ms/update (median of 5 blocks; blocks {:.2}..{:.2})",
        dir.display(),
        if two_tower { "two-tower" } else { "D2RL" },
        manifest.updates,
        ms[2],
        ms[0],
        ms[4]
    );
}

fn time_checkpoint<N: cmsprl::rl::AgentNetworks>(dir: &std::path::Path, updates: usize, threads: usize) -> Vec<f64> {
    let (mut sac, _, _, replay) = cmsprl::rl::load_with::<N>(dir).expect("the checkpoint loads");
    let replay = replay.expect("the checkpoint holds its replay buffer");
    sac.set_threads(threads);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let block = updates.div_ceil(5);
    let mut ms: Vec<f64> = cmsprl::nn::install_awake(&pool, 0, || {
        (0..5)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..block {
                    sac.update(&replay).expect("update");
                }
                t.elapsed().as_secs_f64() * 1e3 / block as f64
            })
            .collect()
    });
    ms.sort_by(f64::total_cmp);
    ms
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("--checkpoint") {
        let dir = std::env::args().nth(2).expect("--checkpoint DIR");
        let updates = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(150);
        let threads = std::env::args().nth(4).and_then(|s| s.parse().ok()).unwrap_or(1);
        bench_checkpoint(std::path::Path::new(&dir), updates, threads);
        return;
    }
    let updates: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    // Optional filters, for profiling one cell: a case name prefix and a thread count.
    let only_case = std::env::args().nth(2).map(|s| s.to_lowercase());
    let only_threads: Option<usize> = std::env::args().nth(3).and_then(|s| s.parse().ok());
    let only_precision = std::env::args().nth(4).map(|s| s.to_lowercase());
    let only_width: Option<usize> = std::env::args().nth(5).and_then(|s| s.parse().ok());
    // An arithmetic asked for that this CPU cannot run is refused with the reason (it printed an empty table).
    if let Some(p) = &only_precision {
        let asked: Precision = p.parse().unwrap_or_else(|e| {
            eprintln!("bench_sac: {e}");
            std::process::exit(2)
        });
        if let Err(why) = asked.check_available() {
            eprintln!("bench_sac: {asked} {why}");
            std::process::exit(2);
        }
    }
    println!(
        "SAC update, D2RL 4-layer actor and twin critics, batch 256, {updates} updates per cell (median of 5 blocks){}",
        tile::unit().map_or(String::new(), |u| format!("; bf16 on {}", u.name()))
    );
    println!("| case | width | threads | arithmetic | ms/update | GFLOP/s | of raw GEMM | of one GEMM per thread |");
    println!("|---|---|---|---|---|---|---|---|");
    // bf16 where the CPU has a unit for it (nn::tile), beside f32.
    let precisions: &[Precision] =
        if tile::available() { &[Precision::F32, Precision::Bf16] } else { &[Precision::F32] };
    let mut raw = std::collections::BTreeMap::new();
    for width in [256, 128] {
        if only_width.is_some_and(|w| w != width) {
            continue;
        }
        for threads in [1, 2] {
            if only_threads.is_some_and(|t| t != threads) {
                continue;
            }
            let gemm_rate = *raw.entry((width, threads)).or_insert_with(|| bench_gemm(width, threads));
            for (name, obs, act) in
                [("Cheetah+skill (59+7, |A|=6)", 66, 6), ("Humanoid+skill (149+7, |A|=21)", 156, 21)]
            {
                if only_case.as_ref().is_some_and(|c| !name.to_lowercase().starts_with(c.as_str())) {
                    continue;
                }
                for &precision in precisions {
                    if only_precision.as_ref().is_some_and(|p| p != precision.name()) {
                        continue;
                    }
                    let (ms, gflops) = bench_update(obs, act, width, threads, updates, precision);
                    // Against faer's product on these threads, and against one product per thread side by
                    // side (what the cores can do at this size when no product is split).
                    let (split, side) = (100.0 * gflops / gemm_rate.0, 100.0 * gflops / gemm_rate.1);
                    println!(
                        "| {name} | {width} | {threads} | {} | {ms:.2} | {gflops:.1} | {split:.0} % | {side:.0} % |",
                        precision.name()
                    );
                }
            }
        }
    }
    for ((width, threads), (split, side_by_side)) in &raw {
        let size = format!("256x{}x{width}", width + 66);
        if *threads == 1 {
            println!("raw faer f32 GEMM {size}, 1 thread: {split:.1} GFLOP/s (best of 7 blocks)");
        } else {
            println!(
                "raw faer f32 GEMM {size}, {threads} threads: {split:.1} GFLOP/s split over them, {side_by_side:.1} GFLOP/s one product per thread side by side (best of 7 blocks each)"
            );
        }
    }
}
