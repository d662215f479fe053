//! `figures`: the paper's pre-training figures (Figs. 7–9) as PNG files from run folders.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cmsprl::experiment::Grid;
use cmsprl::experiment::budget::{budget_charts, budget_markdown, read_budget_study};
use cmsprl::experiment::figures::{
    Fig7Config, Fig8Config, Fig9Config, HiddenPoints, fig7, fig7_grid_runs, fig8, fig9, run_robot,
};
use cmsprl::report::tsne::TsneConfig;
use cmsprl::run::folder::RUNS_DIR;

use crate::args::CliResult;

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("figure").required(true).multiple(true).args(["fig7", "fig7_run", "fig8", "fig9", "budget"])))]
pub struct FiguresArgs {
    /// Fig. 7 from a grid file: the r^f return over pre-training of its CMS-PRL pre-training runs,
    /// mean ± std over seeds, one fig7-<robot>.png per robot (runs without metrics yet are skipped).
    #[arg(long, value_name = "GRID.toml")]
    pub fig7: Option<PathBuf>,
    /// Fig. 7 from pre-training run folders instead (repeatable; grouped by the robot in run.json).
    #[arg(long, value_name = "RUN")]
    pub fig7_run: Vec<PathBuf>,
    /// Fig. 8 of a pre-training run: a t-SNE map of the policy's last hidden layer for random skills,
    /// coloured by their mean r^m (fig8-<robot>.png; repeatable, one per robot).
    #[arg(long, value_name = "RUN")]
    pub fig8: Vec<PathBuf>,
    /// Fig. 9: one pre-training run per activity parameter set (Table 5), in the order to draw them;
    /// the r^m distribution of each module's random skills side by side (fig9-<robot>.png).
    #[arg(long, value_name = "RUN", num_args = 1..)]
    pub fig9: Vec<PathBuf>,
    /// The budget studies under this folder (`results/budget`, written by scripts/budget-*.sh): one
    /// chart per study (budget-pretrain-<robot>.png, budget-task-<robot>-<task>.png, log budget axis,
    /// the paper's score as a line) and their figures as tables in budget.md, all under --out.
    #[arg(long, value_name = "DIR")]
    pub budget: Option<PathBuf>,
    /// Where the PNG files go.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Fig. 7: episodes of the moving average applied to each run.
    #[arg(long, default_value_t = Fig7Config::default().window)]
    pub window: usize,
    /// Figs. 8 and 9: random latent skills per module.
    #[arg(long, default_value_t = Fig8Config::default().skills)]
    pub skills: usize,
    /// Fig. 8: control steps per skill (default: the module's pre-training horizon T).
    #[arg(long)]
    pub fig8_steps: Option<usize>,
    /// Fig. 8: points per skill, hidden vectors at states spread over its rollout (default: one
    /// point per skill, the hidden vector averaged over the rollout).
    #[arg(long)]
    pub fig8_points: Option<usize>,
    /// Fig. 8: t-SNE perplexity (3 × perplexity must be below the number of points − 1).
    #[arg(long, default_value_t = TsneConfig::default().perplexity)]
    pub perplexity: f64,
    /// Fig. 9: control steps per skill (a fall resets the robot and the skill goes on).
    #[arg(long, default_value_t = Fig9Config::default().steps)]
    pub fig9_steps: usize,
    /// Seed of the skills, the resets and the t-SNE start.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn figures(args: FiguresArgs) -> CliResult {
    if let Some(dir) = &args.budget {
        let study = read_budget_study(dir)?;
        for file in budget_charts(&study, &args.out)? {
            println!("wrote {}", file.display());
        }
        let table = args.out.join("budget.md");
        std::fs::write(&table, budget_markdown(&study)).map_err(|e| format!("{}: {e}", table.display()))?;
        println!(
            "wrote {} ({} pre-training budgets, {} task budgets)",
            table.display(),
            study.pretrain.len(),
            study.task.len()
        );
    }
    let mut runs: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    if let Some(file) = &args.fig7 {
        let grid = Grid::load(file, Path::new(RUNS_DIR), Path::new("results"))?;
        let found = fig7_grid_runs(&grid);
        for missing in &found.missing {
            eprintln!(
                "fig7: skipping {} (not finished: a run part-way would cut the other seeds' curves)",
                missing.display()
            );
        }
        if found.by_robot.is_empty() {
            return Err(format!("{}: no finished CMS-PRL pre-training run yet", file.display()).into());
        }
        for (robot, folders) in found.by_robot {
            runs.entry(robot).or_default().extend(folders);
        }
    }
    for run in &args.fig7_run {
        runs.entry(run_robot(run)?).or_default().push(run.clone());
    }
    let c7 = Fig7Config { window: args.window, ..Fig7Config::default() };
    for (robot, folders) in &runs {
        println!("wrote {} ({} runs)", fig7(robot, folders, &args.out, &c7)?.display(), folders.len());
    }
    let c8 = Fig8Config {
        skills: args.skills,
        steps: args.fig8_steps,
        points: args.fig8_points.map_or(HiddenPoints::MeanOverRollout, HiddenPoints::States),
        seed: args.seed,
        tsne: TsneConfig { perplexity: args.perplexity, seed: args.seed, ..TsneConfig::default() },
        ..Fig8Config::default()
    };
    for run in &args.fig8 {
        let (file, data) = fig8(run, &args.out, &c8)?;
        println!(
            "wrote {} ({} points, t-SNE KL divergence {:.3})",
            file.display(),
            data.hidden.len(),
            data.embedding.kl_divergence
        );
    }
    if !args.fig9.is_empty() {
        let c9 = Fig9Config { skills: args.skills, steps: args.fig9_steps, seed: args.seed, ..Fig9Config::default() };
        let (file, groups) = fig9(&args.fig9, &args.out, &c9)?;
        println!("wrote {}", file.display());
        for g in &groups {
            let mean = g.rewards.iter().sum::<f64>() / g.rewards.len() as f64;
            println!("  {:<10} {}: mean r^m {mean:.3} over {} steps", g.name, g.run.display(), g.rewards.len());
        }
    }
    Ok(())
}
