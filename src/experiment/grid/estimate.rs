//! Estimates of a grid's machine time: each stage's wall time from its budget and measured rates (its
//! own metrics once it has some), and the cost of running stages side by side.

use std::path::Path;

use super::{Grid, Stage, StageKind, StageStatus};
use crate::experiment::task_run::TaskMethod;
use crate::hrl::UpdatesPer;
use crate::nn::Precision;

impl Grid {
    /// One line on what `stage` runs and its estimated wall time.
    pub fn describe(&self, stage: &Stage) -> String {
        let status = match self.status(stage) {
            StageStatus::Done => "done",
            // A resume by another build is allowed; the plan says so before it happens (docs/results.md
            // "Which build made a record").
            StageStatus::Partial if self.past_budget(stage).is_some() => {
                "past its budget (refused: move its folder away)"
            }
            StageStatus::Partial if self.other_run(stage).is_some() => "another run's folder (refused: move it away)",
            StageStatus::Partial => match crate::experiment::record::builds(&stage.folder).last() {
                Some(last) if last == crate::run::BUILD => "partial (resumes)",
                Some(_) => "partial (resumes; another build ran it until now)",
                None => "partial (resumes; its record names no build)",
            },
            StageStatus::Missing => "to run",
        };
        let what = match &stage.kind {
            StageKind::Pretrain { config, .. } => format!("{} episodes of {} steps", config.episodes, config.horizon),
            StageKind::Task { spec, .. } => {
                let (n, unit) = spec.budget();
                format!("{n} {unit}")
            }
            StageKind::Eval { episodes } => format!("{episodes} episodes"),
        };
        format!("{status}, {what}, about {}", clock(self.estimate_seconds(stage)))
    }

    /// The plan: every stage with its status, dependencies and estimated wall time, and the totals:
    /// machine time at the grid's threads per stage, and wall time with `jobs` stages side by side
    /// ([`side_by_side_slowdown`]).
    pub fn plan(&self, jobs: usize) -> String {
        let mut out = format!(
            "grid {} ({} stages, runs in {}, build {})\n",
            self.file.name,
            self.stages.len(),
            self.root.display(),
            crate::run::BUILD
        );
        let mut left = 0.0;
        for s in &self.stages {
            let deps = if s.deps.is_empty() { String::new() } else { format!(" after {}", s.deps.join(", ")) };
            out.push_str(&format!("  {:<48} {}{deps}\n", s.id, self.describe(s)));
            if self.status(s) != StageStatus::Done {
                left += self.estimate_seconds(s);
            }
        }
        let jobs = jobs.clamp(1, super::running::MAX_JOBS);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let slowdown = side_by_side_slowdown(jobs, self.file.threads, cores);
        out.push_str(&format!(
            "left: about {} of machine time at {} thread(s) per stage; about {} of wall time with --jobs {jobs} on {cores} cores (each stage {slowdown:.2}× slower side by side)\n",
            clock(left),
            self.file.threads,
            clock(left * slowdown / jobs as f64),
        ));
        out
    }

    /// Estimated wall time of `stage` from its budget and an update rate: its own metrics' when it
    /// has run a while, else the rate other stages of this grid with the same networks measured on
    /// this machine ([`Self::sibling_update_rate`]), else the rates measured on this project's 2-core
    /// machine ([`RATES`]); control steps at [`env_rate`].
    pub fn estimate_seconds(&self, stage: &Stage) -> f64 {
        let measured =
            measured_update_rate(&stage.folder.join("metrics.csv")).or_else(|| self.sibling_update_rate(stage));
        match &stage.kind {
            StageKind::Pretrain { robot, config, .. } => {
                let rate = measured.unwrap_or(match config.sac.precision {
                    Precision::F32 => RATES.pretrain_updates_per_s,
                    Precision::Bf16 => bf16_rate(RATES.pretrain_updates_per_s, RATES.pretrain_bf16_updates_per_s),
                });
                let e = config.episodes as f64;
                let rate = if measured.is_some() { rate } else { rate * thread_speedup(config.run.threads) };
                e * config.horizon as f64 / env_rate(robot) + e * config.updates_per_episode as f64 / rate
            }
            StageKind::Task { spec, .. } => {
                let c = &spec.config;
                let (n, unit) = spec.budget();
                let steps = if unit == "steps" { n as f64 } else { n as f64 * c.horizon as f64 };
                let per_step = c.updates_per_episode as f64 / c.horizon as f64;
                let updates = match (spec.method, c.updates_per) {
                    (TaskMethod::Sac, _) => steps,
                    (TaskMethod::Hrl, UpdatesPer::Horizon) => steps * per_step,
                    // n per episode: a budget in episodes says how many; a budget in steps makes as
                    // many episodes as the measured episode length cuts it into (before the run has
                    // metrics, episodes of T steps: a lower bound).
                    (TaskMethod::Hrl, UpdatesPer::Episode) if unit == "episodes" => {
                        n as f64 * c.updates_per_episode as f64
                    }
                    (TaskMethod::Hrl, UpdatesPer::Episode) => {
                        let length = mean_episode_length(&stage.folder.join("metrics.csv")).unwrap_or(c.horizon as f64);
                        steps / length.max(1.0) * c.updates_per_episode as f64
                    }
                };
                let rate = measured.unwrap_or(
                    thread_speedup(c.run.threads)
                        * match (spec.method, c.sac.precision) {
                            (TaskMethod::Sac, Precision::F32) => RATES.baseline_updates_per_s,
                            (TaskMethod::Sac, Precision::Bf16) => {
                                bf16_rate(RATES.baseline_updates_per_s, RATES.baseline_bf16_updates_per_s)
                            }
                            (TaskMethod::Hrl, Precision::F32) => RATES.controller_updates_per_s,
                            (TaskMethod::Hrl, Precision::Bf16) => {
                                bf16_rate(RATES.controller_updates_per_s, RATES.controller_bf16_updates_per_s)
                            }
                        },
                );
                steps / env_rate(&spec.robot) + updates / rate
            }
            StageKind::Eval { episodes } => *episodes as f64 * 1000.0 / env_rate(self.robot_of(stage)),
        }
    }

    /// The mean update rate that the other stages of this grid running the same networks (the same
    /// kind of stage and method, precision and threads) measured in their run folders, this
    /// machine's (a committed record may come from another machine, so it is not read): one finished
    /// stage calibrates the rest on whatever machine the grid runs. Stages that ran side by side
    /// measured their slowed rate, so a plan with `--jobs 2` counts that slowdown twice: an upper
    /// bound.
    pub fn sibling_update_rate(&self, stage: &Stage) -> Option<f64> {
        let rates: Vec<f64> = self
            .stages
            .iter()
            .filter(|other| other.id != stage.id && same_networks(&other.kind, &stage.kind))
            .filter_map(|other| measured_update_rate(&other.folder.join("metrics.csv")))
            .collect();
        (!rates.is_empty()).then(|| rates.iter().sum::<f64>() / rates.len() as f64)
    }

    fn robot_of<'a>(&'a self, stage: &'a Stage) -> &'a str {
        let task = stage.deps.first().and_then(|d| self.stage(d));
        match task.map(|s| &s.kind) {
            Some(StageKind::Task { spec, .. }) => &spec.robot,
            _ => "cheetah",
        }
    }
}

/// Whether two stages update the same networks at the same cost: pre-trainings of one method, or
/// task stages of one method (SAC baseline or controller), at one precision and thread count.
fn same_networks(a: &StageKind, b: &StageKind) -> bool {
    match (a, b) {
        (StageKind::Pretrain { config: x, .. }, StageKind::Pretrain { config: y, .. }) => {
            x.method == y.method && x.sac.precision == y.sac.precision && x.run.threads == y.run.threads
        }
        (StageKind::Task { spec: x, .. }, StageKind::Task { spec: y, .. }) => {
            x.method == y.method
                && x.config.sac.precision == y.config.sac.precision
                && x.config.run.threads == y.config.run.threads
        }
        _ => false,
    }
}

/// Rates measured on this project's 2-core machine (one stage per core), for estimates before a
/// stage has metrics of its own.
struct Rates {
    /// Pre-training updates (`default` sizes: D2RL 4 × 128, batch 256), in f32 and in bf16.
    pretrain_updates_per_s: f64,
    pretrain_bf16_updates_per_s: f64,
    /// The SAC baseline's updates on the two-tower networks, in f32 and in bf16.
    baseline_updates_per_s: f64,
    baseline_bf16_updates_per_s: f64,
    /// The controller's updates, in f32 and in bf16.
    controller_updates_per_s: f64,
    controller_bf16_updates_per_s: f64,
}

const RATES: Rates = Rates {
    pretrain_updates_per_s: 180.0,
    pretrain_bf16_updates_per_s: 330.0,
    baseline_updates_per_s: 35.0,
    baseline_bf16_updates_per_s: 84.0,
    controller_updates_per_s: 45.0,
    controller_bf16_updates_per_s: 87.0,
};

/// How many times f32's update rate bf16 runs at on AVX-512 BF16 vectors: 1.28–1.49× per SAC update
/// on Zen 5 (docs/machine-time.md "bf16 on AVX-512 vectors").
const VECTOR_BF16_SPEEDUP: f64 = 1.35;

/// A bf16 update rate for this CPU: `on_tiles` (measured on AMX) where bf16 runs on tiles, f32's
/// rate times [`VECTOR_BF16_SPEEDUP`] where it runs on vectors.
fn bf16_rate(f32_rate: f64, on_tiles: f64) -> f64 {
    match crate::nn::tile::unit() {
        Some(crate::nn::tile::Unit::Vectors) => f32_rate * VECTOR_BF16_SPEEDUP,
        _ => on_tiles,
    }
}

/// How many times faster a stage's updates run on `threads` threads than on one (the rates above
/// are one thread's). Measured on 2 cores: the SAC baseline's updates 84 → 157 per s (bf16, Xeon),
/// the paper-size SAC update 31.8 → 15.2 ms (f32, AMD EPYC): about 1.9×. More threads than that are
/// not measured here and count as two.
fn thread_speedup(threads: usize) -> f64 {
    if threads >= 2 { 1.9 } else { 1.0 }
}

/// How many times slower each stage runs with `jobs` side by side, `threads` each, on `cores`
/// cores, than alone: two one-thread stages on this project's 2-core machine take 1.6× as long each
/// (pre-training 178–185 s against 111 s alone, the Cheetah row's grid); stages wanting more threads
/// than there are cores share them besides.
pub fn side_by_side_slowdown(jobs: usize, threads: usize, cores: usize) -> f64 {
    if jobs <= 1 {
        return 1.0;
    }
    let oversubscribed = (jobs * threads) as f64 / cores.max(1) as f64;
    1.6 * oversubscribed.max(1.0)
}

/// Control steps per second of a robot's environment with a policy acting (measured).
fn env_rate(robot: &str) -> f64 {
    match robot {
        "cheetah" => 3000.0,
        "walker" => 2500.0,
        "quadruped" => 1200.0,
        "humanoid" => 500.0,
        _ => 1000.0,
    }
}

/// The mean `updates_per_s` of a run's metrics rows that updated (its own measured rate).
fn measured_update_rate(csv: &Path) -> Option<f64> {
    let rates: Vec<f64> = crate::run::metrics::column(csv, "updates_per_s").into_iter().filter(|&r| r > 0.0).collect();
    (rates.len() >= 3).then(|| rates.iter().sum::<f64>() / rates.len() as f64)
}

/// The mean `episode_length` of a run's metrics rows, once it has a few.
fn mean_episode_length(csv: &Path) -> Option<f64> {
    let lengths = crate::run::metrics::column(csv, "episode_length");
    (lengths.len() >= 3).then(|| lengths.iter().sum::<f64>() / lengths.len() as f64)
}

/// Seconds as `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn grid(text: &str) -> (Grid, PathBuf) {
        // One folder per call: tests running side by side with the same file must not share one.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("cmsprl-unit-grid-{}-{call}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("g.toml");
        std::fs::write(&path, text).unwrap();
        (Grid::load(&path, &dir.join("runs"), &dir.join("results")).unwrap(), dir)
    }

    const FILE: &str = "name = \"u\"\nrobots = [\"walker\"]\ntasks = [\"hurdles\"]\nmethods = [\"sac\", \"cms-prl\"]\n\
        pretrain_seeds = [0]\ntask_seeds = [0]\neval_episodes = 4\nprecision = \"f32\"\n\
        [pretrain]\nepisodes = 100\n[task]\nsteps = 20000\nupdates_per = \"horizon\"\n";

    #[test]
    fn a_stage_without_metrics_is_estimated_from_its_budget_and_the_measured_rates() {
        let (g, dir) = grid(FILE);
        let stage = |id: &str| g.stage(id).unwrap_or_else(|| panic!("{id}"));
        // Pre-training: 100 episodes × T steps at the Walker's env rate, plus 100 × n updates at one
        // thread's f32 rate.
        let StageKind::Pretrain { config, .. } = &stage("pretrain-walker-cms-prl-p0").kind else { unreachable!() };
        let want = 100.0 * config.horizon as f64 / 2500.0 + 100.0 * config.updates_per_episode as f64 / 180.0;
        assert!((g.estimate_seconds(stage("pretrain-walker-cms-prl-p0")) - want).abs() < 1e-9);
        // The SAC baseline: 20,000 steps and one update per step; the controller: n per T steps.
        let sac = 20_000.0 / 2500.0 + 20_000.0 / 35.0;
        assert!((g.estimate_seconds(stage("task-walker-hurdles-sac-p0-t0")) - sac).abs() < 1e-9);
        let StageKind::Task { spec, .. } = &stage("task-walker-hurdles-cms-prl-p0-t0").kind else { unreachable!() };
        let per_step = spec.config.updates_per_episode as f64 / spec.config.horizon as f64;
        let hrl = 20_000.0 / 2500.0 + 20_000.0 * per_step / 45.0;
        assert!((g.estimate_seconds(stage("task-walker-hurdles-cms-prl-p0-t0")) - hrl).abs() < 1e-9);
        // An evaluation: its episodes of up to 1000 steps at the task's robot's env rate.
        assert!((g.estimate_seconds(stage("eval-walker-hurdles-sac-p0-t0")) - 4.0 * 1000.0 / 2500.0).abs() < 1e-9);
        // Every stage is still to run, and the plan's total is theirs.
        assert!(g.stages.iter().all(|s| g.status(s) == StageStatus::Missing));
        let total: f64 = g.stages.iter().map(|s| g.estimate_seconds(s)).sum();
        assert!(g.plan(1).contains(&format!("left: about {} of machine time", clock(total))), "{}", g.plan(1));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_stage_with_metrics_is_estimated_from_its_own_rate() {
        let (g, dir) = grid(FILE);
        let stage = g.stage("pretrain-walker-cms-prl-p0").unwrap();
        std::fs::create_dir_all(&stage.folder).unwrap();
        let rows = "episode,episode_length,updates_per_s\n0,100,0\n1,100,50\n2,100,70\n3,100,60\n";
        std::fs::write(stage.folder.join("metrics.csv"), rows).unwrap();
        let StageKind::Pretrain { config, .. } = &stage.kind else { unreachable!() };
        // The rows that updated average 60 updates/s (the first, before learning starts, is left out).
        let want = 100.0 * config.horizon as f64 / 2500.0 + 100.0 * config.updates_per_episode as f64 / 60.0;
        assert!((g.estimate_seconds(stage) - want).abs() < 1e-9);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_stage_without_metrics_takes_the_rate_its_siblings_measured_here() {
        let two_seeds = FILE.replace("pretrain_seeds = [0]", "pretrain_seeds = [0, 1]");
        let (g, dir) = grid(&two_seeds);
        let p0 = g.stage("pretrain-walker-cms-prl-p0").unwrap();
        let p1 = g.stage("pretrain-walker-cms-prl-p1").unwrap();
        let sac = g.stage("task-walker-hurdles-sac-p0-t0").unwrap();
        let before = (g.estimate_seconds(p1), g.estimate_seconds(sac));
        // Pre-training seed 0 has run a while at 90 updates/s (twice the table's 180 would be
        // half): seed 1 is estimated at that rate, the SAC baseline (other networks) is not.
        std::fs::create_dir_all(&p0.folder).unwrap();
        std::fs::write(p0.folder.join("metrics.csv"), "episode,updates_per_s\n0,0\n1,80\n2,100\n3,90\n").unwrap();
        assert_eq!(g.sibling_update_rate(p1), Some(90.0));
        let StageKind::Pretrain { config, .. } = &p1.kind else { unreachable!() };
        let want = 100.0 * config.horizon as f64 / 2500.0 + 100.0 * config.updates_per_episode as f64 / 90.0;
        assert!((g.estimate_seconds(p1) - want).abs() < 1e-9 && g.estimate_seconds(p1) > before.0);
        assert_eq!(g.sibling_update_rate(sac), None);
        assert_eq!(g.estimate_seconds(sac), before.1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn side_by_side_costs_and_clocks() {
        assert_eq!(side_by_side_slowdown(1, 2, 2), 1.0);
        assert_eq!(side_by_side_slowdown(2, 1, 2), 1.6);
        // Four threads wanted on two cores: shared besides.
        assert_eq!(side_by_side_slowdown(2, 2, 2), 3.2);
        assert_eq!((thread_speedup(1), thread_speedup(2), thread_speedup(8)), (1.0, 1.9, 1.9));
        assert_eq!(clock(3725.4), "1:02:05");
        assert_eq!(clock(-3.0), "0:00:00");
        assert_eq!(super::super::slurm::slurm_time(90_061.0), "1-01:01:01");
        assert_eq!(super::super::slurm::slurm_time(5.0), "0:01:00", "at least a minute");
    }
}
