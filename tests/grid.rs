//! The results grid: a small grid file expands into exactly the expected stages and dependencies; a
//! stage that is done is skipped; a grid stopped part way (a pre-training and a task run short of
//! their budgets) resumes to the same bits as one that never stopped; the Slurm export matches the
//! checked-in scripts; a module replaced under its path is noticed (status, resume, eval); `table` gives the hand-computed means, stds and bold cells, blank cells for
//! what did not run, and an error naming a malformed `eval.json`.

use std::path::{Path, PathBuf};

use cmsprl::experiment::{Grid, StageKind, StageStatus, evaluate_task_run, tables};

mod common;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-grid-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn grid(dir: &Path, text: &str) -> Grid {
    let path = dir.join("g.toml");
    std::fs::write(&path, text).unwrap();
    Grid::load(&path, &dir.join("runs"), &dir.join("results")).unwrap()
}

const SMALL: &str = r#"
name = "small"
robots = ["cheetah", "walker"]
tasks = ["hurdles", "limbos"]
methods = ["sac", "cms-prl"]
pretrain_seeds = [0, 1]
task_seeds = [0]
eval_episodes = 2
precision = "f32"
[pretrain]
preset = "quick"
[task]
preset = "quick"
[robot.walker.task]
steps = 500
updates_per = "horizon"
"#;

#[test]
fn a_small_grid_expands_into_the_expected_stages() {
    let dir = scratch("expand");
    let g = grid(&dir, SMALL);
    let ids: Vec<&str> = g.stages.iter().map(|s| s.id.as_str()).collect();
    // limbos is a Walker and Humanoid task: the Cheetah runs hurdles only.
    let mut expected = vec![
        "pretrain-cheetah-cms-prl-p0".to_string(),
        "pretrain-cheetah-cms-prl-p1".into(),
        "pretrain-walker-cms-prl-p0".into(),
        "pretrain-walker-cms-prl-p1".into(),
    ];
    for (robot, task) in [("cheetah", "hurdles"), ("walker", "hurdles"), ("walker", "limbos")] {
        for method in ["sac", "cms-prl"] {
            for p in [0, 1] {
                expected.push(format!("task-{robot}-{task}-{method}-p{p}-t0"));
                expected.push(format!("eval-{robot}-{task}-{method}-p{p}-t0"));
            }
        }
    }
    assert_eq!(ids, expected);
    let deps = |id: &str| g.stage(id).unwrap().deps.clone();
    assert_eq!(deps("task-walker-limbos-cms-prl-p1-t0"), vec!["pretrain-walker-cms-prl-p1"]);
    assert!(deps("task-walker-limbos-sac-p1-t0").is_empty(), "SAC trains from scratch");
    assert_eq!(deps("eval-cheetah-hurdles-sac-p0-t0"), vec!["task-cheetah-hurdles-sac-p0-t0"]);
    // Seeds 1000 p + t; the Walker's step budget; the controller drives its own pre-training run.
    let StageKind::Task { spec, .. } = &g.stage("task-walker-hurdles-cms-prl-p1-t0").unwrap().kind else { panic!() };
    assert_eq!((spec.config.run.seed, spec.config.total_steps), (1000, Some(500)));
    assert_eq!(spec.config.updates_per, cmsprl::hrl::UpdatesPer::Horizon);
    assert_eq!(spec.skills.as_deref(), Some(g.root.join("pretrain-walker-cms-prl-p1").as_path()));
    let StageKind::Task { spec, .. } = &g.stage("task-cheetah-hurdles-sac-p0-t0").unwrap().kind else { panic!() };
    assert_eq!((spec.config.total_steps, spec.config.updates_per), (None, cmsprl::hrl::UpdatesPer::Episode));
    assert!(g.stages.iter().all(|s| g.status(s) == StageStatus::Missing));
    // Bad files name the file and what is wrong.
    for (text, why) in [
        (SMALL.replace("\"sac\", ", "\"sac\", \"diayn\", "), "unknown method \"diayn\""),
        (SMALL.replace("task_seeds = [0]", "task_seeds = []"), "task_seeds"),
        (SMALL.replace("[robot.walker.task]", "[robot.humanoid.task]"), "humanoid is not in robots"),
        (SMALL.replace("eval_episodes", "eval_episods"), "eval_episods"),
        (SMALL.replace("\"horizon\"", "\"step\""), "unknown variant `step`"),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let err = Grid::load(&path, &dir.join("runs"), &dir.join("results")).unwrap_err().to_string();
        assert!(err.contains("bad.toml") && err.contains(why), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

const QUICK: &str = r#"
name = "quick"
robots = ["cheetah"]
tasks = ["hurdles"]
methods = ["cms-prl"]
pretrain_seeds = [0]
task_seeds = [0]
eval_episodes = 2
[pretrain]
preset = "quick"
episodes = 6
[task]
preset = "quick"
"#;

/// Every file of a run folder that holds numbers (tensors, module, evaluation), by relative path,
/// with the run's id (which checkpoint file names and headers carry) replaced by a placeholder.
fn numbers(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let id = cmsprl::run::folder::RunStamp::of_folder(dir).unwrap().map(|s| s.run_id).unwrap_or_default();
    let strip = |name: String, bytes: Vec<u8>| match id.as_str() {
        "" => (name, bytes),
        id => (name.replace(id, "RUN"), common::without(&bytes, id)),
    };
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "safetensors") || p.ends_with("eval.json") {
                out.push(strip(p.strip_prefix(dir).unwrap().display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_stopped_grid_resumes_to_the_same_bits_and_done_stages_are_skipped() {
    let quiet = |_: &str| {};
    let whole_dir = scratch("whole");
    let whole = grid(&whole_dir, QUICK);
    whole.run(1, &quiet).unwrap();
    assert!(whole.stages.iter().all(|s| whole.status(s) == StageStatus::Done));
    // The same stage ids with another task config: the finished run there is another run, never done,
    // the plan says so, and running the stage is refused naming what differs, before anything
    // touches the folder.
    let changed =
        grid(&whole_dir, &QUICK.replace("[task]\npreset = \"quick\"", "[task]\npreset = \"default\"\nepisodes = 4"));
    assert_eq!(changed.status(&changed.stages[0]), StageStatus::Done, "the pre-training is the same");
    assert_eq!(changed.status(&changed.stages[1]), StageStatus::Partial);
    assert!(changed.describe(&changed.stages[1]).starts_with("another run's folder"));
    let err = changed.run_stage(&changed.stages[1], &quiet).unwrap_err().to_string();
    assert!(err.contains("is another run (checkpoint_every: 2 there, 25 here); move the folder away"), "{err}");
    std::fs::write(whole_dir.join("g.toml"), QUICK).unwrap();

    // A grid stopped part way: its pre-training at 3 of 6 episodes, its task run at 2 of 4.
    let parts_dir = scratch("parts");
    let parts = grid(&parts_dir, QUICK);
    let short = grid(&parts_dir, &QUICK.replace("episodes = 6", "episodes = 3"));
    short.run_stage(&short.stages[0], &quiet).unwrap();
    assert_eq!(parts.status(&parts.stages[0]), StageStatus::Partial);
    parts.run_stage(&parts.stages[0], &quiet).unwrap();
    let short =
        grid(&parts_dir, &QUICK.replace("[task]\npreset = \"quick\"", "[task]\npreset = \"quick\"\nepisodes = 2"));
    short.run_stage(&short.stages[1], &quiet).unwrap();
    assert_eq!(parts.status(&parts.stages[1]), StageStatus::Partial);
    assert!(parts.describe(&parts.stages[1]).starts_with("partial (resumes),"), "{}", parts.describe(&parts.stages[1]));
    assert!(parts.plan(1).contains(&format!("build {}", cmsprl::run::BUILD)), "{}", parts.plan(1));
    // Had another build run it so far, the plan says so before the resume does.
    let task_run = &parts.stages[1].folder;
    let original = std::fs::read(task_run.join("run.json")).unwrap();
    let (mut record, _) = cmsprl::run::folder::read_record(task_run).unwrap().unwrap();
    record.insert("builds".into(), serde_json::json!(["0.1.0+release.0123456789abcdef"]));
    std::fs::write(task_run.join("run.json"), cmsprl::run::seal_json(serde_json::Value::Object(record))).unwrap();
    assert!(parts.describe(&parts.stages[1]).contains("another build ran it until now"));
    std::fs::write(task_run.join("run.json"), original).unwrap();
    assert_eq!(parts.status(&parts.stages[2]), StageStatus::Missing);
    parts.run(2, &quiet).unwrap();
    for (a, b) in whole.stages.iter().zip(&parts.stages) {
        assert_eq!(numbers(&a.folder), numbers(&b.folder), "{}", a.id);
    }

    // Done stages are skipped: nothing in the folders is written again.
    let stamp = |g: &Grid| -> Vec<std::time::SystemTime> {
        g.stages.iter().map(|s| std::fs::metadata(s.folder.join("metrics.csv")).unwrap().modified().unwrap()).collect()
    };
    let before = stamp(&parts);
    parts.run(1, &quiet).unwrap();
    assert_eq!(stamp(&parts), before);

    // A module replaced under the same path (here by one pre-trained from another seed) is not the
    // module the task run was trained over: the task stage is no longer done, resuming it is refused
    // naming the digest, and evaluating it is refused.
    let other_dir = scratch("other-seed");
    let other = grid(&other_dir, &QUICK.replace("pretrain_seeds = [0]", "pretrain_seeds = [1]"));
    other.run_stage(&other.stages[0], &quiet).unwrap();
    copy_dir(&other.stages[0].folder.join("motor_primitives"), &whole.stages[0].folder.join("motor_primitives"));
    assert_eq!(whole.status(&whole.stages[0]), StageStatus::Done);
    assert_eq!(whole.status(&whole.stages[1]), StageStatus::Partial);
    let err = whole.run_stage(&whole.stages[1], &quiet).unwrap_err().to_string();
    assert!(err.contains("skills_digest"), "{err}");
    let err = evaluate_task_run(&whole.stages[1].folder, 2, None).unwrap_err().to_string();
    assert!(err.contains("motor_primitives") && err.contains("not the module"), "{err}");
    std::fs::remove_dir_all(&whole_dir).unwrap();
    std::fs::remove_dir_all(&parts_dir).unwrap();
    std::fs::remove_dir_all(&other_dir).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn the_slurm_export_matches_the_checked_in_scripts() {
    let dir = scratch("slurm");
    let g = grid(&dir, SMALL);
    let out = dir.join("slurm");
    let written = g.slurm(&out, Path::new("/opt/cmsprl/cmsprl"), Path::new("/work/project")).unwrap();
    assert_eq!(written.len(), 7, "{written:?}");
    let (out_abs, grid_abs) = (out.canonicalize().unwrap(), dir.join("g.toml").canonicalize().unwrap());
    let expected = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/slurm");
    for name in [
        "pretrain.sbatch",
        "task.sbatch",
        "eval.sbatch",
        "submit.sh",
        "stages-pretrain.txt",
        "stages-task.txt",
        "stages-eval.txt",
    ] {
        let got = std::fs::read_to_string(out.join(name)).unwrap();
        let got =
            got.replace(&out_abs.display().to_string(), "<DIR>").replace(&grid_abs.display().to_string(), "<GRID>");
        if std::env::var_os("CMSPRL_BLESS").is_some() {
            std::fs::write(expected.join(name), &got).unwrap();
        }
        let want = std::fs::read_to_string(expected.join(name)).unwrap();
        assert_eq!(got, want, "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn eval_json(scores: &[f64]) -> String {
    let n = scores.len() as f64;
    let mean = scores.iter().sum::<f64>() / n;
    let std = (scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n).sqrt();
    serde_json::json!({
        "returns": scores, "forward_velocities": vec![0.0; scores.len()], "lengths": vec![1000; scores.len()],
        "mean_return": mean, "std_return": std, "mean_forward_velocity": 0.0,
        "scores": scores, "mean_score": mean, "std_score": std,
    })
    .to_string()
}

#[test]
fn tables_give_hand_computed_cells_blanks_and_named_errors() {
    let dir = scratch("table");
    let g_text = r#"
name = "t"
robots = ["cheetah"]
tasks = ["hurdles", "gaps"]
methods = ["sac", "aps", "cms-prl"]
pretrain_seeds = [0, 1]
task_seeds = [0]
eval_episodes = 2
precision = "f32"
"#;
    let g = grid(&dir, g_text);
    let put = |id: &str, scores: &[f64]| {
        let folder = g.stage(id).unwrap().folder.clone();
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("eval.json"), eval_json(scores)).unwrap();
    };
    // Hurdles: CMS-PRL runs score 3 and 5 (mean 4 ± 1), SAC 0 and 1 (0.5 ± 0.5); APS not run.
    put("task-cheetah-hurdles-cms-prl-p0-t0", &[2.0, 4.0]);
    put("task-cheetah-hurdles-cms-prl-p1-t0", &[5.0, 5.0]);
    put("task-cheetah-hurdles-sac-p0-t0", &[0.0, 0.0]);
    put("task-cheetah-hurdles-sac-p1-t0", &[1.0, 1.0]);
    // Gaps: one APS run only.
    put("task-cheetah-gaps-aps-p0-t0", &[2.0, 0.0]);
    // The grid's status and plan (`--dry-run`) read these reports, written as before reports were
    // sealed, without writing them: only `table` seals them (below).
    let legacy = g.stage("task-cheetah-hurdles-sac-p1-t0").unwrap().folder.join("eval.json");
    let as_written = std::fs::read(&legacy).unwrap();
    let _ = g.plan(1);
    assert!(g.stages.iter().any(|s| g.status(s) == StageStatus::Done), "the evaluations with reports count as done");
    assert_eq!(std::fs::read(&legacy).unwrap(), as_written, "a status check changed a report");
    let t = tables(std::slice::from_ref(&g), None).unwrap();
    let csv = t.table3.csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "robot,task,sac,aps,diayn-c,cms-prl,random,n_sac,n_aps,n_diayn-c,n_cms-prl");
    assert_eq!(lines[1], "cheetah,gaps,,1.00 ± 0.00,,,,,1,,");
    assert_eq!(lines[2], "cheetah,hurdles,0.50 ± 0.50,,,4.00 ± 1.00,,2,,,2");
    let md = t.table3.markdown(&t.caption);
    assert!(t.caption.contains("; f32 arithmetic;"), "{}", t.caption);
    assert!(md.contains("| cheetah | hurdles | 0.50 ± 0.50 |  |  | **4.00 ± 1.00** |  |"), "{md}");
    assert!(md.contains("| cheetah | gaps |  | **1.00 ± 0.00** |  |  |  |"), "{md}");
    // Under each row, the paper's Table 3 line for it (Cheetah Hurdles: SAC 0.0 ± 0.1 … CMS-PRL 29.3 ± 2.1).
    assert!(md.contains("| cheetah | hurdles | 0.50 ± 0.50 |  |  | **4.00 ± 1.00** |  |\n| | paper | 0.0 ± 0.1 | 31.7 ± 0.6 | 22.4 ± 3.8 | 29.3 ± 2.1 | |\n"), "{md}");
    assert!(t.table4.rows.is_empty() || t.table4.rows.iter().all(|r| r.cells.keys().all(|k| *k == "cms-prl")));
    let written = t.write(&dir.join("results"), false).unwrap();
    assert_eq!(written.len(), 4);
    // A table with fewer filled cells does not overwrite one with more unless forced.
    let fewer = tables(std::slice::from_ref(&grid(&dir, &g_text.replace("\"gaps\"", "\"stairs\""))), None).unwrap();
    let err = fewer.write(&dir.join("results"), false).unwrap_err().to_string();
    assert!(err.contains("table3.csv") && err.contains("holds 3 filled cells and this table 2"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("results/table3.csv")).unwrap(), csv);
    fewer.write(&dir.join("results"), true).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("results/table3.csv")).unwrap(), fewer.table3.csv());
    // A malformed or foreign eval.json is an error naming the file.
    for bad in ["{\"steps\": 3}", "not json", &eval_json(&[1.0]).replace("\"mean_score\":1.0", "\"mean_score\":7.0")] {
        put("task-cheetah-gaps-sac-p0-t0", &[0.0]);
        let path = g.stage("task-cheetah-gaps-sac-p0-t0").unwrap().folder.join("eval.json");
        std::fs::write(&path, bad).unwrap();
        let err = tables(std::slice::from_ref(&g), None).unwrap_err().to_string();
        assert!(err.contains("task-cheetah-gaps-sac-p0-t0/eval.json"), "{bad}: {err}");
    }
    // The reports above were written before reports were sealed: reading one seals it, and an edit
    // that keeps the mean consistent is then found by its seal.
    put("task-cheetah-gaps-sac-p0-t0", &[0.0]);
    let path = g.stage("task-cheetah-hurdles-sac-p1-t0").unwrap().folder.join("eval.json");
    let mut sealed: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert!(sealed.get("crc32").is_some(), "{sealed}");
    for key in ["scores", "returns"] {
        sealed[key] = serde_json::json!([7.0, 7.0]);
    }
    sealed["mean_score"] = 7.0.into();
    std::fs::write(&path, serde_json::to_vec(&sealed).unwrap()).unwrap();
    let err = tables(std::slice::from_ref(&g), None).unwrap_err().to_string();
    assert!(err.contains("task-cheetah-hurdles-sac-p1-t0/eval.json") && err.contains("checksum"), "{err}");
    // Two grids with the same cell (a variant of the settings) are not averaged into one: the later
    // grid's rows are its own, labelled with its name, and the first grid's cells stay as they were.
    put("task-cheetah-hurdles-sac-p1-t0", &[1.0, 1.0]);
    put("task-cheetah-gaps-sac-p0-t0", &[0.0]);
    let variant = grid(&dir, &g_text.replace("name = \"t\"", "name = \"t2\""));
    let folder = variant.stage("task-cheetah-hurdles-cms-prl-p0-t0").unwrap().folder.clone();
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("eval.json"), eval_json(&[9.0, 9.0])).unwrap();
    let both = tables(&[g.clone(), variant], None).unwrap().table3.csv();
    let lines: Vec<&str> = both.lines().collect();
    assert!(lines.contains(&"cheetah,hurdles,0.50 ± 0.50,,,4.00 ± 1.00,,2,,,2"), "{both}");
    assert!(lines.contains(&"cheetah (t2),hurdles,,,,9.00 ± 0.00,,,,,1"), "{both}");
    // So are a later grid's rows where the two share no method: its DIAYN-C cell stands in its own
    // row, not beside the first grid's as if run alike.
    let disjoint = grid(
        &dir,
        &g_text.replace("name = \"t\"", "name = \"t3\"").replace("\"sac\", \"aps\", \"cms-prl\"", "\"diayn-c\""),
    );
    let folder = disjoint.stage("task-cheetah-hurdles-diayn-c-p0-t0").unwrap().folder.clone();
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("eval.json"), eval_json(&[3.0, 3.0])).unwrap();
    let both = tables(&[g.clone(), disjoint], None).unwrap().table3.csv();
    let lines: Vec<&str> = both.lines().collect();
    assert!(lines.contains(&"cheetah,hurdles,0.50 ± 0.50,,,4.00 ± 1.00,,2,,,2"), "{both}");
    assert!(lines.contains(&"cheetah (t3),hurdles,,,3.00 ± 0.00,,,,,1,"), "{both}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The cells of a grid's Table 3, as its CSV.
fn cells(g: &Grid) -> String {
    tables(std::slice::from_ref(g), None).unwrap().table3.csv()
}

#[test]
fn records_outlive_the_run_folders_and_only_a_matching_record_counts() {
    let quiet = |_: &str| {};
    let dir = scratch("records");
    let g = grid(&dir, QUICK);
    g.run(1, &quiet).unwrap();
    let before = cells(&g);
    assert!(before.contains("cheetah,hurdles,"), "{before}");
    // Each record holds the small part of its run, closed by stage.json; no checkpoint.
    for (stage, files) in [
        (
            "pretrain-cheetah-cms-prl-p0",
            &["run.json", "config.json", "metrics.csv", "stage.json", "motor_primitives"][..],
        ),
        (
            "task-cheetah-hurdles-cms-prl-p0-t0",
            &["run.json", "config.json", "metrics.csv", "stage.json", "eval.json"][..],
        ),
    ] {
        let record = g.records.join(stage);
        for f in files {
            assert!(record.join(f).exists(), "{stage}: {f}");
        }
        assert!(!record.join("checkpoint").exists(), "{stage}");
    }
    let t = tables(std::slice::from_ref(&g), None).unwrap();
    assert!(
        t.caption.contains(&format!("f32 on {}: cheetah hurdles", cmsprl::experiment::record::cpu_name())),
        "{}",
        t.caption
    );
    // Each record names the build that made it; a run resumed by another build is named in the
    // caption (with the cell's pre-training, on which the cell's numbers depend too).
    assert_eq!(
        cmsprl::experiment::record::builds(&g.records.join("pretrain-cheetah-cms-prl-p0")),
        [cmsprl::run::BUILD]
    );
    // (The table reads the run folder while there is one.)
    let pretrain = g.finished_folder(g.stage("pretrain-cheetah-cms-prl-p0").unwrap()).unwrap().to_path_buf();
    assert!(!t.caption.contains("builds"), "{}", t.caption);
    let original = std::fs::read(pretrain.join("run.json")).unwrap();
    let (mut record, _) = cmsprl::run::folder::read_record(&pretrain).unwrap().unwrap();
    record.insert("builds".into(), serde_json::json!(["0.1.0+release.0123456789abcdef", cmsprl::run::BUILD]));
    std::fs::write(pretrain.join("run.json"), cmsprl::run::seal_json(serde_json::Value::Object(record))).unwrap();
    let t = tables(std::slice::from_ref(&g), None).unwrap();
    assert!(
        t.caption.contains("Made by two or more builds") && t.caption.ends_with(": pretrain-cheetah-cms-prl-p0."),
        "{}",
        t.caption
    );
    std::fs::write(pretrain.join("run.json"), original.clone()).unwrap();

    // A local pre-training run that is another run than the stage's (here its seed edited) is not
    // the module a task drives while the committed record is the stage's.
    let text = String::from_utf8(original.clone()).unwrap();
    std::fs::write(pretrain.join("run.json"), text.replace("\"seed\": 0", "\"seed\": 7")).unwrap();
    let other = grid(&dir, QUICK);
    let StageKind::Task { spec, .. } = &other.stage("task-cheetah-hurdles-cms-prl-p0-t0").unwrap().kind else {
        panic!()
    };
    assert_eq!(spec.skills.as_deref(), Some(other.records.join("pretrain-cheetah-cms-prl-p0").as_path()));
    std::fs::write(pretrain.join("run.json"), original).unwrap();
    // The task config changed after the grid ran: its run folder holds another run, so neither the
    // task nor its earlier evaluation is done, and the table leaves the cell blank.
    let changed =
        grid(&dir, &QUICK.replace("[task]\npreset = \"quick\"", "[task]\npreset = \"default\"\nepisodes = 4"));
    let eval = changed.stage("eval-cheetah-hurdles-cms-prl-p0-t0").unwrap();
    assert_eq!(changed.status(eval), StageStatus::Missing);
    assert!(cells(&changed).ends_with("cheetah,hurdles,,,,,,,,,\n"), "{}", cells(&changed));

    // The grid's budget lowered after it ran: a run trained past it is another budget's run, not
    // done, its evaluation not counted, and running the stage is refused (a run is never shortened)
    // with a message naming the folder; so is a pre-training past its episodes.
    let lowered = grid(&dir, &QUICK.replace("[task]\npreset = \"quick\"", "[task]\npreset = \"quick\"\nepisodes = 3"));
    let task = lowered.stage("task-cheetah-hurdles-cms-prl-p0-t0").unwrap();
    assert_eq!(lowered.status(task), StageStatus::Partial);
    assert_eq!(lowered.status(lowered.stage("eval-cheetah-hurdles-cms-prl-p0-t0").unwrap()), StageStatus::Missing);
    assert!(cells(&lowered).ends_with("cheetah,hurdles,,,,,,,,,\n"), "{}", cells(&lowered));
    assert!(lowered.describe(task).contains("past its budget"), "{}", lowered.describe(task));
    let err = lowered.run_stage(task, &quiet).unwrap_err().to_string();
    assert!(
        err.contains("at 4 episodes, past the grid's 3") && err.contains("task-cheetah-hurdles-cms-prl-p0-t0"),
        "{err}"
    );
    let fewer = grid(&dir, &QUICK.replace("episodes = 6", "episodes = 5"));
    let pretrain = fewer.stage("pretrain-cheetah-cms-prl-p0").unwrap();
    assert_ne!(fewer.status(pretrain), StageStatus::Done);
    let err = fewer.run_stage(pretrain, &quiet).unwrap_err().to_string();
    assert!(err.contains("at 6 episodes, past the grid's 5"), "{err}");

    // The machine is gone: every stage is done from its record alone, and the tables are the same.
    std::fs::remove_dir_all(dir.join("runs")).unwrap();
    let g = grid(&dir, QUICK);
    assert!(g.stages.iter().all(|s| g.status(s) == StageStatus::Done), "{}", g.plan(1));
    assert_eq!(cells(&g), before);
    let StageKind::Task { spec, .. } = &g.stages[1].kind else { panic!() };
    assert_eq!(spec.skills.as_deref(), Some(g.records.join("pretrain-cheetah-cms-prl-p0").as_path()));

    // A task stage whose module is committed runs on a machine without its pre-training run.
    let more = grid(&dir, &QUICK.replace("task_seeds = [0]", "task_seeds = [0, 1]"));
    assert_eq!(more.status(more.stage("task-cheetah-hurdles-cms-prl-p0-t1").unwrap()), StageStatus::Missing);
    more.run(1, &quiet).unwrap();
    assert!(more.stages.iter().all(|s| more.status(s) == StageStatus::Done));
    assert!(!dir.join("runs/grid-quick/pretrain-cheetah-cms-prl-p0").exists(), "the pre-training did not run again");
    assert!(more.records.join("task-cheetah-hurdles-cms-prl-p0-t1/eval.json").is_file());

    // A record of another run is not counted: another task config, or a record whose identity was
    // changed (here the pre-training's seed), or one that does not close with its stage.json.
    std::fs::remove_dir_all(dir.join("runs")).unwrap();
    let changed =
        grid(&dir, &QUICK.replace("[task]\npreset = \"quick\"", "[task]\npreset = \"default\"\nepisodes = 4"));
    assert_eq!(changed.status(&changed.stages[0]), StageStatus::Done);
    assert_eq!(changed.status(&changed.stages[1]), StageStatus::Missing);
    assert_eq!(changed.status(&changed.stages[2]), StageStatus::Missing);
    assert_eq!(
        cells(&changed),
        "robot,task,sac,aps,diayn-c,cms-prl,random,n_sac,n_aps,n_diayn-c,n_cms-prl\ncheetah,hurdles,,,,,,,,,\n"
    );
    let run_json = g.records.join("pretrain-cheetah-cms-prl-p0/run.json");
    let text = std::fs::read_to_string(&run_json).unwrap();
    std::fs::write(&run_json, text.replace("\"seed\": 0", "\"seed\": 7")).unwrap();
    assert_eq!(g.status(&g.stages[0]), StageStatus::Missing);
    std::fs::write(&run_json, text).unwrap();
    assert_eq!(g.status(&g.stages[0]), StageStatus::Done);
    std::fs::remove_file(g.records.join("task-cheetah-hurdles-cms-prl-p0-t0/stage.json")).unwrap();
    assert_eq!(g.status(&g.stages[1]), StageStatus::Missing);
    assert_eq!(g.status(&g.stages[2]), StageStatus::Missing, "an evaluation counts with its task run");
    // A committed record past the grid's budget is not counted either.
    let lowered = grid(&dir, &QUICK.replace("episodes = 6", "episodes = 5"));
    assert_eq!(lowered.status(&lowered.stages[0]), StageStatus::Missing);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_selection_keeps_the_named_part_of_the_grid() {
    let dir = scratch("select");
    let g = grid(&dir, SMALL);
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let s = g.select(Some(&names(&["walker"])), Some(&names(&["limbos"])), Some(&names(&["cms-prl"]))).unwrap();
    let ids: Vec<&str> = s.stages.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "pretrain-walker-cms-prl-p0",
            "pretrain-walker-cms-prl-p1",
            "task-walker-limbos-cms-prl-p0-t0",
            "eval-walker-limbos-cms-prl-p0-t0",
            "task-walker-limbos-cms-prl-p1-t0",
            "eval-walker-limbos-cms-prl-p1-t0",
        ]
    );
    // The same stages as the whole grid's: same folders, records and settings (the Walker's budget).
    for stage in &s.stages {
        assert_eq!(Some(stage), g.stage(&stage.id), "{}", stage.id);
    }
    let err = g.select(None, Some(&names(&["stairs"])), None).unwrap_err().to_string();
    assert!(err.contains("g.toml") && err.contains("--tasks stairs") && err.contains("hurdles, limbos"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every grid file in `grids/` loads, and each of its stages' configs validates; the three rows'
/// files hold every method of Tables 3 and 4, two pre-training seeds and f32 (their machines have no
/// matrix tiles), and the Walker's and Humanoid's hold all six tasks.
#[test]
fn every_committed_grid_file_loads_and_the_rows_hold_the_whole_protocol() {
    let dir = scratch("committed");
    let mut files: Vec<PathBuf> = std::fs::read_dir("grids")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    for file in &files {
        let grid = match Grid::load(file, &dir.join("runs"), &dir.join("results")) {
            Ok(grid) => grid,
            // A bf16 grid (the Cheetah row's) is refused, by name, where the CPU has no matrix tiles.
            Err(e)
                if Grid::read(file).unwrap().precision == Some(cmsprl::nn::Precision::Bf16)
                    && cmsprl::nn::Precision::fastest() != cmsprl::nn::Precision::Bf16 =>
            {
                assert!(e.to_string().contains("AMX"), "{}: {e}", file.display());
                continue;
            }
            Err(e) => panic!("{}: {e}", file.display()),
        };
        for stage in &grid.stages {
            let valid = match &stage.kind {
                StageKind::Pretrain { config, .. } => config.validate().map_err(|e| e.to_string()),
                StageKind::Task { spec, .. } => spec.config.validate().map_err(|e| e.to_string()),
                StageKind::Eval { .. } => Ok(()),
            };
            valid.unwrap_or_else(|e| panic!("{}: {}: {e}", file.display(), stage.id));
        }
    }
    for (row, tasks) in [("walker", 6), ("quadruped", 5), ("humanoid", 6)] {
        let file = Grid::read(Path::new(&format!("grids/{row}.toml"))).unwrap();
        assert_eq!(file.robots, [row]);
        assert_eq!(file.tasks.len(), tasks, "{row}");
        assert_eq!(file.methods, ["sac", "aps", "diayn-c", "cms-prl", "no-sd", "no-activity-reward"], "{row}");
        assert_eq!(file.pretrain_seeds, [0, 1], "{row}");
        assert_eq!(file.precision, Some(cmsprl::nn::Precision::F32), "{row}");
    }
    // The β = 0.9 Walker variant is the Walker row's CMS-PRL column with its config file laid over
    // the preset: the same stages by name, other runs by identity.
    let load =
        |name: &str| Grid::load(Path::new(&format!("grids/{name}.toml")), &dir.join("runs"), &dir.join("results"));
    let (paper, variant) = (load("walker").unwrap(), load("walker-beta0.9").unwrap());
    let pretrain = |g: &Grid| match &g.stage("pretrain-walker-cms-prl-p0").unwrap().kind {
        StageKind::Pretrain { config, .. } => config.clone(),
        _ => unreachable!(),
    };
    let (a, b) = (pretrain(&paper), pretrain(&variant));
    assert_eq!((a.beta, b.beta), (0.5, 0.9));
    assert_eq!(cmsprl::skills::PretrainConfig { beta: 0.5, ..b.clone() }, a, "only β differs");
    // The Cheetah row's f32 twin is the bf16 row's file but for its name and arithmetic.
    let read = |name: &str| Grid::read(Path::new(&format!("grids/{name}.toml"))).unwrap();
    let (bf16, f32) = (read("cheetah"), read("cheetah-f32"));
    use cmsprl::nn::Precision;
    assert_eq!((bf16.precision, f32.precision), (Some(Precision::Bf16), Some(Precision::F32)));
    let renamed = cmsprl::experiment::GridFile { name: f32.name.clone(), precision: f32.precision, ..bf16 };
    assert_eq!(renamed, f32, "only the name and the precision differ");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_grid_config_file_is_checked_and_errors_name_it() {
    let dir = scratch("variant");
    std::fs::create_dir_all(dir.join("variants")).unwrap();
    let grid_file = |over: &str| {
        let text = format!(
            "name = \"v\"\nrobots = [\"cheetah\"]\ntasks = [\"hurdles\"]\nmethods = [\"cms-prl\"]\n\
             pretrain_seeds = [0]\ntask_seeds = [0]\nprecision = \"f32\"\n[pretrain]\nconfig = \"variants/{over}\"\n"
        );
        std::fs::write(dir.join("g.toml"), text).unwrap();
        Grid::load(&dir.join("g.toml"), &dir.join("runs"), &dir.join("results"))
    };
    std::fs::write(dir.join("variants/ok.toml"), "beta = 0.7\n").unwrap();
    let g = grid_file("ok.toml").unwrap();
    assert!(matches!(&g.stages[0].kind, StageKind::Pretrain { config, .. } if config.beta == 0.7));
    std::fs::write(dir.join("variants/bad.toml"), "beta = 7.0\n").unwrap();
    let err = grid_file("bad.toml").unwrap_err().to_string();
    assert!(err.contains("variants/bad.toml") && err.contains("beta"), "{err}");
    let err = grid_file("missing.toml").unwrap_err().to_string();
    assert!(err.contains("variants/missing.toml"), "{err}");
    // The seed and the threads are the grid's to set for every stage: a variant that sets them (at
    // the file's top level, as files did before the `[run]` block, or in it) is refused.
    for (name, text, field) in
        [("seed.toml", "seed = 4\n", "run.seed"), ("threads.toml", "[run]\nthreads = 2\n", "run.threads")]
    {
        std::fs::write(dir.join("variants").join(name), text).unwrap();
        let err = grid_file(name).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(field), "{err}");
    }
    // The budget and the arithmetic too, where the grid names them (this grid names its precision):
    // a variant's value would be overridden without a word. Where the grid is silent, the variant's
    // budget stands.
    std::fs::write(dir.join("variants/bf16.toml"), "[sac]\nprecision = \"bf16\"\n").unwrap();
    let err = grid_file("bf16.toml").unwrap_err().to_string();
    assert!(err.contains("bf16.toml") && err.contains("sac.precision"), "{err}");
    std::fs::write(dir.join("variants/short.toml"), "episodes = 50\n").unwrap();
    let g = grid_file("short.toml").unwrap();
    assert!(matches!(&g.stages[0].kind, StageKind::Pretrain { config, .. } if config.episodes == 50));
    let text = std::fs::read_to_string(dir.join("g.toml")).unwrap();
    std::fs::write(dir.join("g.toml"), format!("{text}episodes = 100\n")).unwrap();
    let err = Grid::load(&dir.join("g.toml"), &dir.join("runs"), &dir.join("results")).unwrap_err().to_string();
    assert!(err.contains("short.toml") && err.contains("sets episodes"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_random_floor_runs_the_rows_episode_length() {
    let dir = scratch("random-floor");
    // At `quick` the controller's episodes are T = 60 control steps, not the task's 1000: the floor
    // beside the row is the random policy over the same 60, on the same evaluation seeds.
    let g = grid(
        &dir,
        "name = \"r\"\nrobots = [\"cheetah\"]\ntasks = [\"vtrack\"]\nmethods = [\"sac\"]\npretrain_seeds = [0]\n\
         task_seeds = [0]\neval_episodes = 2\nprecision = \"f32\"\n[task]\npreset = \"quick\"\n",
    );
    let folder = g.stage("task-cheetah-vtrack-sac-p0-t0").unwrap().folder.clone();
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("eval.json"), eval_json(&[1.0, 1.0])).unwrap();
    let floor = |steps: usize| {
        let model = std::sync::Arc::new(cmsprl::robot::RobotModel::load("cheetah").unwrap());
        let mut env = cmsprl::task::make_env(model, "vtrack", Some(steps)).unwrap();
        let mut random = cmsprl::env::RandomPolicy::new(0x5eed);
        let report = cmsprl::run::evaluate(env.as_mut(), 3, |i| i as u64, &mut random).unwrap();
        (report.mean_score, report.std_score)
    };
    let row = &tables(std::slice::from_ref(&g), Some(3)).unwrap().table3.rows[0];
    let random = row.random.unwrap();
    assert_eq!((random.mean, random.std, random.n), (floor(60).0, floor(60).1, 3));
    // The task's own 1000 steps give the random policy another score (4.0 against 0.0 over 60), so the
    // check above tells the two lengths apart.
    assert_ne!(floor(60), floor(1000));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_caption_gives_each_robots_pretraining_budget() {
    let dir = scratch("caption");
    let text = "name = \"c\"\nrobots = [\"cheetah\", \"walker\"]\ntasks = [\"hurdles\"]\nmethods = [\"cms-prl\"]\n\
                pretrain_seeds = [0]\ntask_seeds = [0]\nprecision = \"f32\"\n[pretrain]\nepisodes = 600\n";
    let caption = |text: &str| tables(std::slice::from_ref(&grid(&dir, text)), None).unwrap().caption;
    let one = caption(text);
    assert!(one.contains("; pre-training 600 episodes of 100 steps, task training"), "{one}");
    // The Walker's own budget is named with it, not hidden behind the first stage's.
    let two = caption(&format!("{text}[robot.walker.pretrain]\nepisodes = 2000\n"));
    assert!(
        two.contains("pre-training 600 episodes of 100 steps (cheetah), 2000 episodes of 100 steps (walker)"),
        "{two}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
