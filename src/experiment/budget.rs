//! The budget studies (docs/budget.md): how a pre-training run's skills and a task run's score grow
//! with the budget, read from the records `scripts/budget-pretrain.sh` and
//! `scripts/budget-controller.sh` write under `results/budget/`:
//! - `<robot>/e<episodes>/`: a pre-training run's record at that budget plus its skills report
//!   (`skills.json`, the share of latent skills that stand, move and do both); `<robot>@<variant>/`
//!   the same for a diagnostic variant of the paper's settings (its run.json says which);
//! - `<robot>-<task>-<method>-seed<s>/s<steps>/`: a task run's record at that many control steps
//!   with its evaluation (`eval.json`); `…-seed<s>@<variant>/` the same over another module (another
//!   pre-training budget, say).
//!
//! Charts: one per robot for pre-training (`budget-pretrain-<robot>.png`) and one per task run study
//! (`budget-task-<robot>-<task>.png`, every method and seed of that cell, the paper's score as a
//! line), both on a logarithmic budget axis.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::ExperimentError;
use super::paper::paper_score;
use super::table::read_eval;
use crate::report::plot::{Chart, Series, render_chart};
use crate::skills::SkillSummary;

/// A pre-training run at one budget.
#[derive(Clone, Debug, PartialEq)]
pub struct PretrainPoint {
    pub robot: String,
    /// A diagnostic variant of the paper's settings (folder `<robot>@<variant>`, run with a config
    /// file laid over the preset): shown in the table, left out of the chart.
    pub variant: Option<String>,
    pub episodes: u64,
    pub skills: SkillSummary,
    /// Σ of the run's `episode_seconds` up to this budget.
    pub wall_seconds: f64,
    /// Mean of the run's `updates_per_s` over its rows that updated.
    pub updates_per_s: f64,
}

/// A task run at one budget.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskPoint {
    pub robot: String,
    pub task: String,
    /// `hrl` (the controller) or `sac`.
    pub method: String,
    /// The study's variant (`…@<variant>`: another module for the same cell), its own line on the chart.
    pub variant: Option<String>,
    pub seed: u64,
    pub steps: u64,
    pub score: f64,
    pub score_std: f64,
    pub wall_seconds: f64,
}

/// Everything under a budget folder, sorted by study and budget.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BudgetStudy {
    pub pretrain: Vec<PretrainPoint>,
    pub task: Vec<TaskPoint>,
}

fn file_error(path: &Path, why: impl ToString) -> ExperimentError {
    ExperimentError::File { path: path.to_path_buf(), why: why.to_string() }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ExperimentError> {
    let text = std::fs::read_to_string(path).map_err(|e| file_error(path, e))?;
    serde_json::from_str(&text).map_err(|e| file_error(path, e))
}

/// Sub-folders of `dir` named `<prefix><number>`, with the number.
fn budgets(dir: &Path, prefix: char) -> Result<Vec<(u64, PathBuf)>, ExperimentError> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| file_error(dir, e))? {
        let path = entry.map_err(|e| file_error(dir, e))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        if let Some(n) = name.strip_prefix(prefix).and_then(|n| n.parse::<u64>().ok())
            && path.is_dir()
        {
            out.push((n, path));
        }
    }
    out.sort();
    Ok(out)
}

/// Reads the studies under `dir` (`results/budget`). A budget folder without its closing file
/// (`skills.json`, `eval.json`: a study still running) is left out.
pub fn read_budget_study(dir: &Path) -> Result<BudgetStudy, ExperimentError> {
    let mut study = BudgetStudy::default();
    let mut studies: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| file_error(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    studies.sort();
    for folder in studies {
        let name = folder.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        let wall = |run: &Path| crate::run::metrics::column(&run.join("metrics.csv"), "episode_seconds").iter().sum();
        match name.split('-').collect::<Vec<_>>()[..] {
            [name] => {
                let (robot, variant) = match name.split_once('@') {
                    Some((robot, variant)) => (robot, Some(variant.to_string())),
                    None => (name, None),
                };
                for (episodes, run) in budgets(&folder, 'e')? {
                    if !run.join("skills.json").is_file() {
                        continue;
                    }
                    let rates: Vec<f64> = crate::run::metrics::column(&run.join("metrics.csv"), "updates_per_s")
                        .into_iter()
                        .filter(|&r| r > 0.0)
                        .collect();
                    study.pretrain.push(PretrainPoint {
                        robot: robot.into(),
                        variant: variant.clone(),
                        episodes,
                        skills: read_json(&run.join("skills.json"))?,
                        wall_seconds: wall(&run),
                        updates_per_s: rates.iter().sum::<f64>() / rates.len().max(1) as f64,
                    });
                }
            }
            [robot, task, method, seed] => {
                let (seed, variant) = match seed.split_once('@') {
                    Some((seed, variant)) => (seed, Some(variant.to_string())),
                    None => (seed, None),
                };
                let seed = seed.strip_prefix("seed").and_then(|s| s.parse().ok());
                let seed = seed.ok_or_else(|| file_error(&folder, "not <robot>-<task>-<method>-seed<N>"))?;
                for (steps, run) in budgets(&folder, 's')? {
                    if !run.join("eval.json").is_file() {
                        continue;
                    }
                    let eval = read_eval(&run.join("eval.json"))?;
                    study.task.push(TaskPoint {
                        robot: robot.into(),
                        task: task.into(),
                        method: method.into(),
                        variant: variant.clone(),
                        seed,
                        steps,
                        score: eval.mean_score,
                        score_std: eval.std_score,
                        wall_seconds: wall(&run),
                    });
                }
            }
            _ => return Err(file_error(&folder, "not a budget study (<robot> or <robot>-<task>-<method>-seed<N>)")),
        }
    }
    Ok(study)
}

/// A horizontal line at `y` over the x range of `series`.
fn level(label: String, y: f64, series: &[Series]) -> Option<Series> {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    lo.is_finite().then(|| Series { label, points: vec![(lo, y), (hi, y)] })
}

fn write_png(chart: &Chart, path: &Path) -> Result<PathBuf, ExperimentError> {
    let image = render_chart(chart).map_err(|e| file_error(path, e))?;
    crate::report::gif::write_png(path, &image).map_err(|e| file_error(path, e))
}

/// A budget chart: the budget on a logarithmic x axis.
fn budget_chart(title: String, x_label: &str, series: Vec<Series>) -> Chart {
    Chart { title, x_label: x_label.into(), series, width: 720, height: 400, log_x: true }
}

/// Writes the study's charts into `out`; their paths.
pub fn budget_charts(study: &BudgetStudy, out: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    std::fs::create_dir_all(out).map_err(|e| file_error(out, e))?;
    let mut written = Vec::new();
    let mut robots: BTreeMap<&str, Vec<&PretrainPoint>> = BTreeMap::new();
    for p in study.pretrain.iter().filter(|p| p.variant.is_none()) {
        robots.entry(&p.robot).or_default().push(p);
    }
    for (robot, points) in robots {
        let line = |label: &str, f: &dyn Fn(&SkillSummary) -> f64| Series {
            label: label.into(),
            points: points.iter().map(|p| (p.episodes as f64, f(&p.skills))).collect(),
        };
        let speed = points.first().map_or(0.5, |p| p.skills.moving_speed);
        let mut series = vec![
            line("stand all T steps", &|s| s.standing),
            line(&format!("move > {speed} m/s"), &|s| s.moving),
            line("stand and move", &|s| s.standing_and_moving),
            line("discriminator accuracy", &|s| s.discrete_accuracy.unwrap_or(f64::NAN)),
        ];
        series.extend(level("a quarter".into(), 0.25, &series));
        let title = format!("{robot}: share of 200 latent skills against pre-training episodes (CMS-PRL, seed 0)");
        let chart = budget_chart(title, "pre-training episodes (log scale)", series);
        written.push(write_png(&chart, &out.join(format!("budget-pretrain-{robot}.png")))?);
    }
    let mut cells: BTreeMap<(&str, &str), Vec<&TaskPoint>> = BTreeMap::new();
    for p in &study.task {
        cells.entry((&p.robot, &p.task)).or_default().push(p);
    }
    for ((robot, task), points) in cells {
        let mut runs: BTreeMap<(&str, u64, Option<&str>), Vec<(f64, f64)>> = BTreeMap::new();
        for p in &points {
            runs.entry((&p.method, p.seed, p.variant.as_deref())).or_default().push((p.steps as f64, p.score));
        }
        let name = |m: &str| if m == "hrl" { "CMS-PRL controller" } else { "SAC" };
        let mut series: Vec<Series> =
            runs.iter()
                .map(|((m, s, v), pts)| Series {
                    label: format!("{} seed {s}{}", name(m), v.map_or(String::new(), |v| format!(" ({v})"))),
                    points: pts.clone(),
                })
                .collect();
        for method in runs.keys().map(|(m, _, _)| *m).collect::<std::collections::BTreeSet<_>>() {
            let paper = if method == "hrl" { "cms-prl" } else { "sac" };
            if let Some((score, _)) = paper_score(robot, task, paper) {
                series.extend(level(format!("paper {}: {score}", name(method)), score, &series));
            }
        }
        let title = format!("{robot} {task}: evaluation score against task-training control steps");
        let chart = budget_chart(title, "control steps (log scale)", series);
        written.push(write_png(&chart, &out.join(format!("budget-task-{robot}-{task}.png")))?);
    }
    Ok(written)
}

/// The study as two markdown tables (pre-training, task training).
pub fn budget_markdown(study: &BudgetStudy) -> String {
    let mut out = String::from(
        "| robot | episodes | stand | move | stand and move | median speed (m/s) | median steps | accuracy | ρ | wall (min) | updates/s |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    for p in &study.pretrain {
        let s = &p.skills;
        out.push_str(&format!(
            "| {} | {} | {:.0} % | {:.0} % | {:.0} % | {:.2} | {:.0} | {} | {} | {:.1} | {:.0} |\n",
            p.variant.as_ref().map_or(p.robot.clone(), |v| format!("{} ({v})", p.robot)),
            p.episodes,
            100.0 * s.standing,
            100.0 * s.moving,
            100.0 * s.standing_and_moving,
            s.median_speed,
            s.median_steps,
            opt(s.discrete_accuracy),
            opt(s.activity_spearman),
            p.wall_seconds / 60.0,
            p.updates_per_s
        ));
    }
    out.push_str("\n| robot | task | method | seed | control steps | score | paper | wall (min) |\n|---|---|---|---|---|---|---|---|\n");
    for p in &study.task {
        let paper = paper_score(&p.robot, &p.task, if p.method == "hrl" { "cms-prl" } else { "sac" });
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2} ± {:.2} | {} | {:.1} |\n",
            p.robot,
            p.task,
            if p.method == "hrl" { "CMS-PRL" } else { "SAC" },
            p.variant.as_ref().map_or(p.seed.to_string(), |v| format!("{} ({v})", p.seed)),
            p.steps,
            p.score,
            p.score_std,
            paper.map_or("–".into(), |(m, s)| format!("{m:.1} ± {s:.1}")),
            p.wall_seconds / 60.0
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::EvalReport;

    fn summary(standing: f64, moving: f64, both: f64) -> SkillSummary {
        SkillSummary {
            latent_skills: 200,
            horizon: 100,
            moving_speed: 0.5,
            standing,
            moving,
            standing_and_moving: both,
            median_speed: 0.3,
            median_steps: 100.0,
            discrete_accuracy: Some(0.8),
            activity_spearman: None,
        }
    }

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn a_study_folder_reads_into_points_charts_and_tables() {
        let dir = std::env::temp_dir().join(format!("cmsprl-budget-study-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for (episodes, both) in [(600, 0.1), (2000, 0.3)] {
            let run = dir.join(format!("walker/e{episodes}"));
            write(&run.join("skills.json"), &serde_json::to_string(&summary(0.9, 0.4, both)).unwrap());
            write(&run.join("metrics.csv"), "episode,updates_per_s,episode_seconds\n0,0,1.5\n1,40,2.5\n2,60,3\n");
        }
        let variant = dir.join("walker@beta0.9/e600");
        write(&variant.join("skills.json"), &serde_json::to_string(&summary(0.5, 0.5, 0.5)).unwrap());
        write(&variant.join("metrics.csv"), "episode,updates_per_s,episode_seconds\n0,10,1\n");
        // A budget still running (no skills.json yet) is left out.
        write(&dir.join("walker/e6000/metrics.csv"), "episode,updates_per_s,episode_seconds\n0,0,1\n");
        let eval = EvalReport {
            returns: vec![1.0, 3.0],
            scores: vec![1.0, 3.0],
            mean_score: 2.0,
            std_score: 1.0,
            ..EvalReport::default()
        };
        write(&dir.join("walker-hurdles-hrl-seed1/s100000/eval.json"), &serde_json::to_string(&eval).unwrap());
        write(&dir.join("walker-hurdles-hrl-seed1@e2000/s100000/eval.json"), &serde_json::to_string(&eval).unwrap());

        let study = read_budget_study(&dir).unwrap();
        let points: Vec<_> = study.pretrain.iter().map(|p| (p.episodes, p.variant.as_deref())).collect();
        assert_eq!(points, [(600, None), (2000, None), (600, Some("beta0.9"))]);
        let first = &study.pretrain[0];
        assert_eq!((first.wall_seconds, first.updates_per_s), (7.0, 50.0));
        assert_eq!(study.pretrain[1].skills.standing_and_moving, 0.3);
        let task = &study.task[0];
        assert_eq!((task.method.as_str(), task.seed, task.steps, task.score), ("hrl", 1, 100000, 2.0));
        assert_eq!(study.task[1].variant.as_deref(), Some("e2000"));

        let table = budget_markdown(&study);
        assert!(table.contains("| walker | 2000 | 90 % | 40 % | 30 % |"), "{table}");
        assert!(table.contains("| walker (beta0.9) | 600 | 50 % |"), "{table}");
        // Walker Hurdles: the paper's CMS-PRL score sits beside ours.
        let paper = paper_score("walker", "hurdles", "cms-prl").unwrap();
        assert!(table.contains(&format!("| walker | hurdles | CMS-PRL | 1 | 100000 | 2.00 ± 1.00 | {:.1} ± {:.1} |", paper.0, paper.1)), "{table}");

        assert!(table.contains("| walker | hurdles | CMS-PRL | 1 (e2000) | 100000 |"), "{table}");
        let charts = budget_charts(&study, &dir.join("out")).unwrap();
        assert_eq!(charts.len(), 2);
        assert!(charts.iter().all(|c| c.is_file()));

        std::fs::create_dir_all(dir.join("not-a-study")).unwrap();
        let err = read_budget_study(&dir).unwrap_err().to_string();
        assert!(err.contains("not-a-study"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
