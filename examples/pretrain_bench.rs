//! Pre-training benchmark: runs one pre-training, then the skill report, and prints the issue's
//! figures: discriminator accuracy at the end (chance 1/C), Spearman ρ between h(z) and each
//! discrete skill's mean r^m, environment steps/s and updates/s.
//!
//! cargo run --release --example pretrain_bench -- [--robot cheetah] [--method cms-prl]
//!     [--preset default] [--seed 0] [--episodes N] [--threads T] [--fixed-alpha A] [--skill-std S] [--sd-form paper|tanh]
//!     [--precision f32|bf16]
//!
//! Writes `runs/bench-<robot>-<method>-<preset>-seed<S>/` (config, metrics.csv, checkpoint,
//! motor_primitives, skills.csv).

use cmsprl::run::JobConfig;
use std::path::PathBuf;
use std::time::Instant;

use cmsprl::run::Preset;
use cmsprl::skills::{Method, PretrainConfig, SkillReportConfig, pretrain, skill_report_for_run};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let robot = arg("--robot").unwrap_or_else(|| "cheetah".into());
    let method: Method = arg("--method").unwrap_or_else(|| "cms-prl".into()).parse()?;
    let preset: Preset = arg("--preset").unwrap_or_else(|| "default".into()).parse()?;
    let seed: u64 = arg("--seed").map_or(Ok(0), |s| s.parse())?;
    let mut config = PretrainConfig::preset(preset, method);
    if let Some(e) = arg("--episodes") {
        config.episodes = e.parse()?;
    }
    if let Some(t) = arg("--threads") {
        config.run.threads = t.parse()?;
    }
    // The networks' arithmetic (default: the fastest this CPU has; bf16 needs matrix tiles).
    if let Some(p) = arg("--precision") {
        config.sac.precision = p.parse().map_err(|e| format!("--precision: {e}"))?;
    }
    println!("arithmetic: {}", config.sac.precision);
    // DIAYN-style runs usually fix α (≈ 0.1) instead of learning it toward −|A| entropy.
    if let Some(a) = arg("--fixed-alpha") {
        config.sac.learn_alpha = false;
        config.sac.init_alpha = a.parse()?;
    }
    // σ of the per-step latent noise z^c = tanh(μ + σ ε) (paper: 0.3).
    if let Some(sd) = arg("--skill-std") {
        config.skill_std = sd.parse()?;
    }
    if let Some(f) = arg("--sd-form") {
        config.sd_form = match f.as_str() {
            "printed" | "paper" => cmsprl::skills::SdForm::Printed,
            "unit" => cmsprl::skills::SdForm::Unit,
            "tanh" => cmsprl::skills::SdForm::Tanh,
            other => return Err(format!("--sd-form {other}: expected tanh, unit or printed").into()),
        };
    }
    let tag = arg("--sd-form").map_or(String::new(), |f| format!("-sd{f}"))
        + &arg("--fixed-alpha").map_or(String::new(), |a| format!("-alpha{a}"))
        + &arg("--skill-std").map_or(String::new(), |s| format!("-sigma{s}"))
        + &arg("--precision").map_or(String::new(), |p| format!("-{p}"));
    let run = PathBuf::from("runs").join(format!("bench-{robot}-{method}-{}-seed{seed}{tag}", preset.name()));
    println!(
        "pre-training {robot} / {method} / {} ({} episodes) into {}",
        preset.name(),
        config.episodes,
        run.display()
    );
    let t = Instant::now();
    let every = (config.episodes / 20).max(1);
    let summary = pretrain(&robot, &config.clone().with_seed(seed), &run, false, &mut |r| {
        if (r.episode + 1) % every == 0 {
            println!(
                "episode {:>6} steps {:>8} | r^f {:>8.2} r^m {:>7.2} r^z {:>7.2} | disc acc {:.2} | SD {:.2} | critic {:.3} α {:.3} | {:.0} steps/s {:.0} updates/s | {:.0} s",
                r.episode + 1,
                r.env_steps,
                r.fusion_return,
                r.motor_return,
                r.mi_return,
                r.discriminator_accuracy,
                r.sd_objective,
                r.critic_loss,
                r.alpha,
                r.env_steps_per_s,
                r.updates_per_s,
                t.elapsed().as_secs_f64()
            );
        }
        Ok(())
    })?;
    let wall = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let report = skill_report_for_run(&run, &SkillReportConfig { seed, ..SkillReportConfig::default() })?;
    println!("\n{robot} / {method} / {} preset, seed {seed}", preset.name());
    println!(
        "  pre-training wall time        {wall:.0} s ({} episodes, {} env steps, {} updates)",
        summary.episodes, summary.env_steps, summary.updates
    );
    println!(
        "  environment steps/s           {:.0} (collection only)",
        summary.env_steps as f64 / summary.env_seconds.max(1e-9)
    );
    println!(
        "  updates/s                     {:.1} (SD + discriminator + SAC)",
        summary.updates as f64 / summary.update_seconds.max(1e-9)
    );
    println!("  discriminator accuracy, training (last 10 % of episodes)  {:.3}", summary.final_discriminator_accuracy);
    if let Some(a) = report.discrete_accuracy {
        println!(
            "  discriminator accuracy, skill report (discrete z)        {a:.3}  (chance {:.2})",
            1.0 / config.num_skills as f64
        );
    }
    match report.activity_spearman {
        Some(rho) => println!("  Spearman ρ(h(z), mean r^m per discrete skill)            {rho:.3}"),
        None => println!("  Spearman ρ: undefined (no discrete skills, or constant values)"),
    }
    for r in report.rows.iter().filter(|r| r.kind == "discrete") {
        println!(
            "    z = {} h = {:.2}: r^m/step {:>7.3} speed {:>6.2} m/s disc acc {:.2}",
            r.skill, r.activity, r.mean_motor_reward, r.forward_speed, r.discriminator_accuracy
        );
    }
    let latent: Vec<f64> = report.rows.iter().filter(|r| r.kind == "latent").map(|r| r.mean_motor_reward).collect();
    if !latent.is_empty() {
        let (lo, hi) = latent.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        println!("  {} latent skills: r^m/step from {lo:.3} to {hi:.3}", latent.len());
    }
    println!("  skill report {:.0} s, written to {}", t.elapsed().as_secs_f64(), run.join("skills.csv").display());
    Ok(())
}
