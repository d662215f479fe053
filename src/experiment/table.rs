//! The paper's tables from a grid's evaluations: Table 3 (SAC, APS, DIAYN-C, CMS-PRL per robot ×
//! task) and Table 4 (No SD, No h(z)r^m, CMS-PRL). A cell is the mean ± std over its runs of each
//! run's mean evaluation score (population std, as numpy's default), `n` the runs it holds; a cell
//! with no evaluated run is blank, never zero. The random policy's score (uniform actions, the same
//! evaluation seeds) stands beside each row as the floor. A cell reads each run's finished folder:
//! the run on this machine, or its committed record under `results/` (so a cell survives the
//! machine), and the caption says which arithmetic and CPU each row's cells came from. In Markdown
//! each row has the paper's line under it (`experiment::paper`, one decimal as the paper prints);
//! the CSV holds ours only.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::ExperimentError;
use super::grid::{Grid, StageKind};
use super::record::StageRecord;
use crate::env::RandomPolicy;
use crate::robot::RobotModel;
use crate::run::{EvalReport, evaluate};

/// Mean ± std over `n` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub mean: f64,
    pub std: f64,
    pub n: usize,
}

impl Cell {
    fn of(scores: &[f64]) -> Option<Cell> {
        if scores.is_empty() {
            return None;
        }
        let (mean, std) = crate::run::eval::mean_std(scores);
        Some(Cell { mean, std, n: scores.len() })
    }
    fn text(&self) -> String {
        format!("{:.2} ± {:.2}", self.mean, self.std)
    }
}

/// One robot × task row of a table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The row's label: the robot, or the robot and a variant grid's name ("walker (walker-beta0.9)").
    pub robot: String,
    /// The robot itself, whose line of the paper's table stands under this row.
    pub paper_robot: String,
    pub task: String,
    /// By column name; absent: not run (or not evaluated) yet.
    pub cells: BTreeMap<&'static str, Cell>,
    pub random: Option<Cell>,
}

/// One table: its columns and rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub name: &'static str,
    pub columns: Vec<&'static str>,
    pub rows: Vec<Row>,
}

/// Tables 3 and 4 of a grid, with the caption that says at what budget they were made.
#[derive(Clone, Debug, PartialEq)]
pub struct Tables {
    pub table3: Table,
    pub table4: Table,
    pub caption: String,
}

const TABLE3: [&str; 4] = ["sac", "aps", "diayn-c", "cms-prl"];
const TABLE4: [&str; 3] = ["no-sd", "no-activity-reward", "cms-prl"];

/// Reads every evaluated task run of `grids` (one grid a row, as a row's grid file says) into Tables 3
/// and 4. With `random_episodes`, each row also gets the random policy's score over that many
/// evaluation episodes (seeds 0..N−1).
pub fn tables(grids: &[Grid], random_episodes: Option<usize>) -> Result<Tables, ExperimentError> {
    let mut scores: BTreeMap<(String, String), BTreeMap<&'static str, Vec<f64>>> = BTreeMap::new();
    // The arithmetic and CPU of each evaluated cell's runs: "f32 on AMD EPYC" → the rows.
    let mut sources: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut captions = Vec::new();
    // The stages behind the cells that more than one build ran (resumed by another build).
    let mut several_builds: Vec<String> = Vec::new();
    // Which grid each cell comes from: two grids with the same row are other runs of it (a variant
    // of the settings), so a later grid's rows that an earlier grid has too are its own rows, the
    // robot labelled with the grid's name ("walker (walker-beta0.9)"), never averaged into the
    // first's cells nor set beside them as if run alike (even where the two share no method).
    let mut owner: BTreeMap<(String, String, &'static str), String> = BTreeMap::new();
    let mut robot_of: BTreeMap<String, String> = BTreeMap::new();
    // Each row's episode length T, which its cells were evaluated over and the random floor runs.
    let mut horizon_of: BTreeMap<(String, String), usize> = BTreeMap::new();
    for grid in grids {
        let mut task_wall = 0.0;
        let shares = |robot: &str, task: &str| {
            owner.iter().any(|((r, t, _), g)| r == robot && t == task && *g != grid.file.name)
        };
        let labels: BTreeMap<(String, String), String> = grid
            .stages
            .iter()
            .filter_map(|s| match &s.kind {
                StageKind::Task { spec, .. } => Some((spec.robot.clone(), spec.task.clone())),
                _ => None,
            })
            .map(|(robot, task)| {
                let label = if shares(&robot, &task) { format!("{robot} ({})", grid.file.name) } else { robot.clone() };
                ((robot, task), label)
            })
            .collect();
        for stage in &grid.stages {
            let StageKind::Task { spec, method, .. } = &stage.kind else { continue };
            let label = labels[&(spec.robot.clone(), spec.task.clone())].clone();
            owner.entry((label.clone(), spec.task.clone(), method.name())).or_insert_with(|| grid.file.name.clone());
            robot_of.insert(label.clone(), spec.robot.clone());
            horizon_of.entry((label.clone(), spec.task.clone())).or_insert(spec.config.horizon);
            let row = scores.entry((label.clone(), spec.task.clone())).or_default();
            let column = row.entry(method.name()).or_default();
            // Only an evaluation of the run as it stands, at the grid's episode count, fills a cell.
            let eval_stage = grid.stage(&stage.id.replacen("task-", "eval-", 1));
            let finished = eval_stage.and_then(|e| grid.finished_folder(e));
            let Some(folder) = finished else {
                // An evaluation there is of an older run or another count: checked, not counted.
                if stage.folder.join("eval.json").exists() {
                    read_eval_and_seal(&stage.folder.join("eval.json"))?;
                }
                continue;
            };
            task_wall += wall_seconds(&folder.join("metrics.csv"));
            column.push(read_eval_and_seal(&folder.join("eval.json"))?.mean_score);
            let source = StageRecord::read(folder).map_or_else(
                || format!("{} on {}", spec.config.sac.precision, super::record::cpu_name()),
                |r| r.arithmetic(),
            );
            // A cell's numbers come from its task run and the module it was trained on.
            let pretrain = stage
                .deps
                .iter()
                .filter_map(|d| grid.stage(d))
                .filter(|d| matches!(d.kind, StageKind::Pretrain { .. }));
            for (id, made) in std::iter::once((&stage.id, folder))
                .chain(pretrain.filter_map(|p| grid.finished_folder(p).map(|f| (&p.id, f))))
            {
                if super::record::made_by_several_builds(made) && !several_builds.contains(id) {
                    several_builds.push(id.clone());
                }
            }
            let rows = sources.entry(source).or_default();
            let name = format!("{label} {}", spec.task);
            if !rows.contains(&name) {
                rows.push(name);
            }
        }
        let pretrain_wall: f64 = grid
            .stages
            .iter()
            .filter(|s| matches!(s.kind, StageKind::Pretrain { .. }))
            .filter_map(|s| grid.finished_folder(s).map(|f| wall_seconds(&f.join("metrics.csv"))))
            .sum();
        captions.push(caption(grid, pretrain_wall, task_wall));
    }
    let mut rows = Vec::new();
    for ((robot, task), by_method) in scores {
        let random = match random_episodes {
            Some(n) => Some(random_floor(&robot_of[&robot], &task, horizon_of[&(robot.clone(), task.clone())], n)?),
            None => None,
        };
        let cells = by_method.iter().filter_map(|(m, s)| Cell::of(s).map(|c| (*m, c))).collect();
        let paper_robot = robot_of[&robot].clone();
        rows.push(Row { robot, paper_robot, task, cells, random });
    }
    // A table none of the grids has a method of stays empty.
    let keep = |columns: &[&'static str]| -> Vec<Row> {
        if !columns.iter().any(|c| grids.iter().any(|g| g.file.methods.iter().any(|m| m == c))) {
            return Vec::new();
        }
        let only = |r: &Row| r.cells.iter().filter(|(m, _)| columns.contains(m)).map(|(m, c)| (*m, *c)).collect();
        rows.iter().map(|r| Row { cells: only(r), ..r.clone() }).collect()
    };
    let table3 = Table { name: "Table 3", columns: TABLE3.to_vec(), rows: keep(&TABLE3) };
    let table4 = Table { name: "Table 4", columns: TABLE4.to_vec(), rows: keep(&TABLE4) };
    let mut caption = captions.join(" ");
    if !sources.is_empty() {
        let by: Vec<String> = sources.iter().map(|(source, rows)| format!("{source}: {}", rows.join(", "))).collect();
        caption.push_str(&format!(" Runs by arithmetic and CPU: {}.", by.join("; ")));
    }
    if !several_builds.is_empty() {
        caption.push_str(&format!(
            " Made by two or more builds (resumed by another; each reproduces under neither alone): {}.",
            several_builds.join(", ")
        ));
    }
    Ok(Tables { table3, table4, caption })
}

/// A task run's `eval.json`, checked (also the budget study's), without writing anything: what the
/// grid's status and plan read (a `--dry-run` changes no file).
pub(super) fn read_eval(path: &Path) -> Result<EvalReport, ExperimentError> {
    checked_eval(path).map(|(report, _)| report)
}

/// [`read_eval`], and a report from before reports were sealed, checked field by field, sealed once
/// where the file can be written (a read-only copy is read as it is): what `table` reads, since it
/// writes the tables of these records beside them.
pub(super) fn read_eval_and_seal(path: &Path) -> Result<EvalReport, ExperimentError> {
    let (report, sealed) = checked_eval(path)?;
    if !sealed {
        let text = crate::run::seal_json(serde_json::to_value(&report).expect("reports serialise"));
        if crate::run::write_atomic(path, |w| std::io::Write::write_all(w, &text)).is_ok() {
            eprintln!("{}: sealed (written before evaluation reports carried a checksum)", path.display());
        }
    }
    Ok(report)
}

/// The checked report, and whether its file was sealed.
fn checked_eval(path: &Path) -> Result<(EvalReport, bool), ExperimentError> {
    let bad = |why: String| ExperimentError::File { path: path.to_path_buf(), why };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let mut value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not an evaluation report: {e}")))?;
    let sealed = crate::run::unseal_json_if_sealed(&mut value)
        .map_err(|why| bad(format!("not the report as written: {why}")))?;
    let report: EvalReport =
        serde_json::from_value(value).map_err(|e| bad(format!("not an evaluation report: {e}")))?;
    if report.scores.is_empty() || report.scores.len() != report.returns.len() {
        return Err(bad(format!("{} scores for {} episodes", report.scores.len(), report.returns.len())));
    }
    let mean = report.scores.iter().sum::<f64>() / report.scores.len() as f64;
    if !mean.is_finite() || (mean - report.mean_score).abs() > 1e-9 * mean.abs().max(1.0) {
        return Err(bad(format!("mean_score {} is not the mean of its scores ({mean})", report.mean_score)));
    }
    Ok((report, sealed))
}

/// The random policy's mean ± std score over `episodes` episodes (one "run" per episode) of the
/// row's T control steps (or the task's episode, if shorter), as its cells were evaluated.
fn random_floor(robot: &str, task: &str, horizon: usize, episodes: usize) -> Result<Cell, ExperimentError> {
    let model = Arc::new(RobotModel::load(robot)?);
    let task_steps = super::task_run::task_env(model.clone(), task)?.horizon();
    let mut env = crate::task::make_env(model, task, Some(horizon.min(task_steps)))?;
    let report = evaluate(env.as_mut(), episodes, |i| i as u64, &mut RandomPolicy::new(0x5eed))?;
    Ok(Cell { mean: report.mean_score, std: report.std_score, n: episodes })
}

/// Σ of a metrics file's `episode_seconds` (0 for a run without the column or file).
fn wall_seconds(csv: &Path) -> f64 {
    crate::run::metrics::column(csv, "episode_seconds").iter().sum()
}

fn caption(grid: &Grid, pretrain_wall: f64, task_wall: f64) -> String {
    let f = &grid.file;
    // Each pre-training budget with the robots it is for (a grid may set one per robot).
    let mut pre: Vec<((u64, usize), Vec<&str>)> = Vec::new();
    let mut budgets: Vec<String> = Vec::new();
    for s in &grid.stages {
        match &s.kind {
            StageKind::Pretrain { config, robot } => {
                let budget = (config.episodes, config.horizon);
                match pre.iter_mut().find(|(b, _)| *b == budget) {
                    Some((_, robots)) if !robots.contains(&robot.as_str()) => robots.push(robot),
                    Some(_) => {}
                    None => pre.push((budget, vec![robot])),
                }
            }
            StageKind::Task { spec, method, .. } => {
                let (n, unit) = spec.budget();
                let b = format!("{n} {unit} ({})", if method.name() == "sac" { "SAC" } else { "controller" });
                if !budgets.contains(&b) {
                    budgets.push(b);
                }
            }
            StageKind::Eval { .. } => {}
        }
    }
    let pre = match pre.as_slice() {
        [] => "no pre-training".to_string(),
        [((e, t), _)] => format!("pre-training {e} episodes of {t} steps"),
        several => {
            let each =
                several.iter().map(|((e, t), robots)| format!("{e} episodes of {t} steps ({})", robots.join(", ")));
            format!("pre-training {}", each.collect::<Vec<_>>().join(", "))
        }
    };
    let task = if budgets.is_empty() { String::new() } else { format!(", task training {}", budgets.join(", ")) };
    // The arithmetic changes the bits of every run (docs/method.md "Arithmetic"), so the table says it.
    let arithmetic = match f.precision {
        Some(p) => format!("{p} arithmetic"),
        None => "each run's default arithmetic (bf16 on matrix tiles, else f32)".into(),
    };
    format!(
        "Grid {}: mean ± std of the evaluation score over {} pre-training × {} task seeds per cell ({} evaluation episodes each); {pre}{task}; {arithmetic}; machine time {:.1} h pre-training, {:.1} h task training. Blank: not run yet.",
        f.name,
        f.pretrain_seeds.len(),
        f.task_seeds.len(),
        f.eval_episodes,
        pretrain_wall / 3600.0,
        task_wall / 3600.0,
    )
}

impl Table {
    /// Markdown, the best mean of each row in bold, the random floor beside it, and under each row
    /// the paper's scores for it (blank where the paper has none).
    pub fn markdown(&self, caption: &str) -> String {
        let header: Vec<String> = self.columns.iter().map(|c| column_title(c).to_string()).collect();
        let mut out = format!("**{}.** {caption}\n\n| robot | task | {} | random |\n", self.name, header.join(" | "));
        out.push_str(&format!("|---|---|{}---|\n", "---|".repeat(self.columns.len())));
        for r in &self.rows {
            let best = r.cells.values().map(|c| c.mean).fold(f64::NEG_INFINITY, f64::max);
            let cells: Vec<String> = self
                .columns
                .iter()
                .map(|c| match r.cells.get(c) {
                    Some(cell) if cell.mean == best => format!("**{}**", cell.text()),
                    Some(cell) => cell.text(),
                    None => String::new(),
                })
                .collect();
            let random = r.random.map_or(String::new(), |c| c.text());
            out.push_str(&format!("| {} | {} | {} | {random} |\n", r.robot, r.task, cells.join(" | ")));
            let paper: Vec<String> = self
                .columns
                .iter()
                .map(|c| {
                    super::paper::paper_score(&r.paper_robot, &r.task, c)
                        .map_or(String::new(), |(mean, std)| format!("{mean:.1} ± {std:.1}"))
                })
                .collect();
            out.push_str(&format!("| | paper | {} | |\n", paper.join(" | ")));
        }
        out
    }

    /// CSV: `robot,task,<columns…>,random,n_<columns…>`, each cell "mean ± std", blank when not run.
    pub fn csv(&self) -> String {
        let n_cols: Vec<String> = self.columns.iter().map(|c| format!("n_{c}")).collect();
        let mut out = format!("robot,task,{},random,{}\n", self.columns.join(","), n_cols.join(","));
        for r in &self.rows {
            let cells: Vec<String> =
                self.columns.iter().map(|c| r.cells.get(c).map_or(String::new(), Cell::text)).collect();
            let ns: Vec<String> =
                self.columns.iter().map(|c| r.cells.get(c).map_or(String::new(), |x| x.n.to_string())).collect();
            let random = r.random.map_or(String::new(), |c| c.text());
            out.push_str(&format!("{},{},{},{random},{}\n", r.robot, r.task, cells.join(","), ns.join(",")));
        }
        out
    }
}

impl Tables {
    /// Writes `table3.md`, `table3.csv`, `table4.md`, `table4.csv` into `dir`. Unless `force`, a
    /// table already there with more filled cells than this one is kept and the write refused: its
    /// cells came from runs or records that are not here, and a blank is not a result.
    pub fn write(&self, dir: &Path, force: bool) -> Result<Vec<PathBuf>, ExperimentError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| ExperimentError::File { path: dir.to_path_buf(), why: e.to_string() })?;
        for (stem, table) in [("table3", &self.table3), ("table4", &self.table4)] {
            let path = dir.join(format!("{stem}.csv"));
            let Ok(old) = std::fs::read_to_string(&path) else { continue };
            let (had, has) = (filled_cells(&old), filled_cells(&table.csv()));
            if had > has && !force {
                return Err(ExperimentError::File {
                    path,
                    why: format!(
                        "holds {had} filled cells and this table {has}: the runs or records of the others are not here \
                         (results/<grid>/); pass --force to overwrite, or --out elsewhere"
                    ),
                });
            }
        }
        let mut written = Vec::new();
        for (stem, table) in [("table3", &self.table3), ("table4", &self.table4)] {
            for (ext, text) in [("md", table.markdown(&self.caption)), ("csv", table.csv())] {
                let path = dir.join(format!("{stem}.{ext}"));
                crate::run::write_atomic(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
                written.push(path);
            }
        }
        Ok(written)
    }
}

/// The method cells of a table's CSV that hold a score.
fn filled_cells(csv: &str) -> usize {
    let mut lines = csv.lines();
    let Some(header) = lines.next() else { return 0 };
    let methods: Vec<usize> = header
        .split(',')
        .enumerate()
        .filter(|(i, name)| *i >= 2 && *name != "random" && !name.starts_with("n_"))
        .map(|(i, _)| i)
        .collect();
    lines.map(|l| l.split(',').enumerate().filter(|(i, c)| methods.contains(i) && !c.is_empty()).count()).sum()
}

/// The paper's name of a column.
fn column_title(column: &str) -> &str {
    match column {
        "sac" => "SAC",
        "aps" => "APS",
        "diayn-c" => "DIAYN-C",
        "cms-prl" => "CMS-PRL",
        "no-sd" => "No SD",
        "no-activity-reward" => "No h(z)r^m",
        other => other,
    }
}
