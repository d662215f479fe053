//! `eval`: a task-training run's deterministic policy on seeds 0..N−1, written to `eval.json`, and
//! optionally episode 0 rendered.

use std::path::PathBuf;

use crate::args::CliResult;

#[derive(clap::Args)]
pub struct EvalArgs {
    /// The task-training run folder (runs/<name>).
    #[arg(long)]
    pub run: PathBuf,
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Also render episode 0 to this GIF.
    #[arg(long)]
    pub render: Option<PathBuf>,
}

pub fn eval(args: EvalArgs) -> CliResult {
    let report = cmsprl::experiment::evaluate_task_run(&args.run, args.episodes, args.render.as_deref())?;
    println!(
        "{} episodes: score {:.2} ± {:.2}, return {:.2} ± {:.2}",
        report.scores.len(),
        report.mean_score,
        report.std_score,
        report.mean_return,
        report.std_return
    );
    if let Some(gif) = &args.render {
        println!("wrote {}", gif.display());
    }
    println!("wrote {}", args.run.join("eval.json").display());
    Ok(())
}
