//! The paper's pre-training figures (Figs. 7–9) from tiny pre-training runs: each builder writes a
//! PNG of the expected size, the band of Fig. 7 holds its mean line (in the numbers and in the
//! pixels), the policy's hidden vectors are what Fig. 8 embeds, and bad input is an error naming
//! the file.

use cmsprl::run::JobConfig;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use cmsprl::experiment::figures::{
    Fig7Config, Fig8Config, Fig9Config, FigureError, HiddenPoints, fig7, fig7_band, fig8, fig9, run_robot,
};
use cmsprl::report::band::{BandChart, BandSeries, render_band_chart};
use cmsprl::report::plot::series_color;
use cmsprl::report::tsne::{TsneConfig, TsneError};
use cmsprl::skills::{Method, PretrainedModule, SkillError, pretrain};

mod common;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-figures-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Two tiny CMS-PRL pre-trainings of the Cheetah (seeds 0 and 1), made once for every test.
fn runs() -> &'static [PathBuf] {
    static RUNS: OnceLock<Vec<PathBuf>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let root = scratch("runs");
        let mut config = common::tiny_pretrain(Method::CmsPrl);
        config.episodes = 8;
        (0..2)
            .map(|seed| {
                let dir = root.join(format!("pretrain-cheetah-cms-prl-p{seed}"));
                pretrain("cheetah", &config.clone().with_seed(seed), &dir, false, &mut |_| Ok(())).unwrap();
                dir
            })
            .collect()
    })
}

/// Width and height of a PNG file, from its header.
fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn fig7_averages_the_smoothed_runs_and_writes_one_png_per_robot() {
    let out = scratch("fig7");
    let runs = runs();
    assert_eq!(run_robot(&runs[0]).unwrap(), "cheetah");
    let band = fig7_band(runs, 20).unwrap();
    assert_eq!(band.x, (0..8).map(f64::from).collect::<Vec<_>>());
    // The band is mean ± std, the mean that of the two runs' moving averages (checked below).
    let (lo, hi) = (band.lower(), band.upper());
    assert!((0..8).all(|i| (lo[i] - (band.mean[i] - band.std[i])).abs() < 1e-12
        && (hi[i] - (band.mean[i] + band.std[i])).abs() < 1e-12));
    assert!(band.std.iter().any(|&s| s > 0.0), "two runs of other seeds differ somewhere");
    let column = |run: &Path| -> Vec<f64> {
        let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        let mut lines = text.lines();
        let col = lines.next().unwrap().split(',').position(|c| c == "fusion_return").unwrap();
        lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
    };
    let (a, b) = (column(&runs[0]), column(&runs[1]));
    let avg = |v: &[f64], i: usize| v[..=i].iter().sum::<f64>() / (i + 1) as f64;
    for i in 0..8 {
        let (ma, mb) = (avg(&a, i), avg(&b, i));
        assert!((band.mean[i] - (ma + mb) / 2.0).abs() < 1e-9);
        assert!((band.std[i] - (ma - mb).abs() / 2.0).abs() < 1e-9);
    }
    let file = fig7("cheetah", runs, &out, &Fig7Config::default()).unwrap();
    assert_eq!(file, out.join("fig7-cheetah.png"));
    assert_eq!(png_size(&file), (720, 420));
    // A run folder without metrics is an error naming the file.
    let err = fig7("cheetah", &[out.join("nowhere")], &out, &Fig7Config::default()).unwrap_err();
    assert!(err.to_string().contains("nowhere/metrics.csv"), "{err}");
    assert!(matches!(fig7("cheetah", &[], &out, &Fig7Config::default()), Err(FigureError::Spec(_))));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn the_band_chart_shades_mean_plus_minus_std_around_the_mean_line() {
    // A rising mean with a std that grows: the shaded band must lie around the line in each column.
    let x: Vec<f64> = (0..50).map(f64::from).collect();
    let mean: Vec<f64> = x.iter().map(|v| v * 0.1).collect();
    let std: Vec<f64> = x.iter().map(|v| 0.2 + v * 0.02).collect();
    let series = vec![BandSeries { label: "mean".into(), x, mean, std }];
    let chart = BandChart {
        title: "t".into(),
        x_label: "episode".into(),
        y_label: "r^f".into(),
        band_label: "+/- 1 std".into(),
        series,
        width: 400,
        height: 300,
    };
    let image = render_band_chart(&chart).unwrap();
    let line = series_color(0);
    let close = |p: [u8; 4], c: [u8; 3], tol: i32| (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= tol);
    // The band's tint: the line colour at 28 % over white.
    let tint: [u8; 3] = std::array::from_fn(|k| (255.0 + (line[k] as f64 - 255.0) * 0.28).round() as u8);
    let mut checked = 0;
    // Columns left of the legend (top right).
    for x in (90..=250).step_by(10) {
        let rows: Vec<(u32, [u8; 4])> = (0..300).map(|y| (y, image.pixel(x, y).unwrap())).collect();
        let line_rows: Vec<u32> = rows.iter().filter(|(_, p)| close(*p, line, 30)).map(|(y, _)| *y).collect();
        let band_rows: Vec<u32> = rows.iter().filter(|(_, p)| close(*p, tint, 6)).map(|(y, _)| *y).collect();
        assert!(!line_rows.is_empty() && band_rows.len() > 4, "column {x}: line {line_rows:?}, band {band_rows:?}");
        let (top, bottom) = (band_rows[0], band_rows[band_rows.len() - 1]);
        assert!(
            line_rows.iter().all(|&y| top < y && y < bottom),
            "column {x}: the line (rows {line_rows:?}) lies inside the band (rows {top}..{bottom})"
        );
        // The band is tinted above and below the line.
        assert!(band_rows.iter().any(|&y| y < line_rows[0]) && band_rows.iter().any(|&y| y > line_rows[0]));
        checked += 1;
    }
    assert!(checked >= 10);
    let bad = BandChart { series: vec![BandSeries { std: vec![0.0; 3], ..chart.series[0].clone() }], ..chart };
    assert!(render_band_chart(&bad).is_err(), "a std per x is required");
}

#[test]
fn the_hidden_vector_is_the_actors_last_hidden_layer() {
    let mut module = PretrainedModule::load(&runs()[0].join("motor_primitives")).unwrap();
    let (obs, z) = (vec![0.1f32; module.obs_dim()], vec![0.3f32; module.skill_dim()]);
    let h = module.hidden(&obs, &z).unwrap();
    assert_eq!(h.len(), module.manifest.config.sac.hidden_width);
    assert!(h.iter().all(|v| v.is_finite() && *v >= 0.0), "post-ReLU activations: {h:?}");
    assert!(h.iter().any(|v| *v > 0.0));
    // The same input gives the same vector, another skill another.
    assert_eq!(module.hidden(&obs, &z).unwrap(), h);
    assert_ne!(module.hidden(&obs, &vec![-0.9; module.skill_dim()]).unwrap(), h);
    let err = module.hidden(&obs[1..], &z).unwrap_err();
    assert!(matches!(err, SkillError::Mismatch { what: "observation length", .. }), "{err}");
}

#[test]
fn fig8_embeds_the_hidden_vectors_of_random_skills_coloured_by_motor_reward() {
    let out = scratch("fig8");
    let tsne = TsneConfig { perplexity: 4.0, iterations: 500, ..TsneConfig::default() };
    let config = Fig8Config { skills: 16, steps: Some(15), tsne: tsne.clone(), ..Fig8Config::default() };
    let (file, data) = fig8(&runs()[0], &out, &config).unwrap();
    assert_eq!(file, out.join("fig8-cheetah.png"));
    assert_eq!(png_size(&file), (720, 560));
    assert_eq!((data.skills.len(), data.hidden.len(), data.embedding.points.len()), (16, 16, 16));
    assert!(data.skills.iter().flatten().all(|v| (-1.0..1.0).contains(v)));
    assert!(data.skill_motor_reward.iter().all(|r| r.is_finite()));
    assert!(data.hidden.iter().all(|h| h.len() == 16));
    // Several points per skill: hidden vectors at states along the rollout.
    let config = Fig8Config { points: HiddenPoints::States(3), ..config };
    let (_, data) = fig8(&runs()[0], &out, &config).unwrap();
    assert_eq!(data.hidden.len(), 16 * 3);
    assert_eq!(data.point_skill[..6], [0, 0, 0, 1, 1, 1]);
    // A perplexity the points cannot support is refused before any rollout, naming both numbers.
    let config = Fig8Config { skills: 10, tsne: TsneConfig { perplexity: 30.0, ..tsne }, ..Fig8Config::default() };
    let err = fig8(&runs()[0], &out, &config).unwrap_err();
    assert!(matches!(err, FigureError::Tsne { source: TsneError::Perplexity { points: 10, .. }, .. }), "{err}");
    // Sizes past what a figure can hold are refused before any rollout, naming the field.
    let config = Fig8Config { skills: usize::MAX, points: HiddenPoints::States(3), ..Fig8Config::default() };
    let err = fig8(&runs()[0], &out, &config).unwrap_err();
    assert!(matches!(&err, FigureError::Spec(why) if why.contains("skills")), "{err}");
    let config = Fig8Config { skills: 200, points: HiddenPoints::States(usize::MAX), ..Fig8Config::default() };
    let err = fig8(&runs()[0], &out, &config).unwrap_err();
    assert!(matches!(&err, FigureError::Spec(why) if why.contains("points")), "{err}");
    let err = fig8(&out.join("missing-run"), &out, &Fig8Config::default()).unwrap_err();
    assert!(err.to_string().contains("missing-run") && err.to_string().contains("motor_primitives"), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn fig9_draws_one_distribution_per_module() {
    let out = scratch("fig9");
    let config = Fig9Config { skills: 5, steps: 30, ..Fig9Config::default() };
    let (file, groups) = fig9(runs(), &out, &config).unwrap();
    assert_eq!(file, out.join("fig9-cheetah.png"));
    assert_eq!(png_size(&file), (800, 480));
    assert_eq!(groups.len(), 2);
    for g in &groups {
        assert_eq!(g.name, "Normal");
        // Every skill runs its full 30 steps (a fall resets the robot and the skill goes on).
        assert_eq!(g.rewards.len(), 5 * 30);
        assert!(g.rewards.iter().all(|r| r.is_finite()));
    }
    assert!(matches!(fig9(&[], &out, &config), Err(FigureError::Spec(_))));
    let huge = Fig9Config { steps: 100_000_000_000_000_000, ..config.clone() };
    let err = fig9(runs(), &out, &huge).unwrap_err();
    assert!(matches!(&err, FigureError::Spec(why) if why.contains("steps")), "{err}");
    let many = Fig9Config { skills: 1_000_000, steps: 1_000, ..config.clone() };
    assert!(matches!(fig9(runs(), &out, &many), Err(FigureError::Spec(_))));
    // A folder that is no pre-training run is refused, named, before anything is rolled out.
    let err = fig9(&[runs()[0].clone(), out.join("not-a-run")], &out, &config).unwrap_err();
    assert!(matches!(&err, FigureError::Run { path, .. } if path.ends_with("not-a-run")), "{err}");
    // The figure varies the activity set alone: a module of a method without h(z), or one
    // pre-trained with another setting (here β), is refused, named; Fig. 7 refuses the first too.
    let [diayn, beta] = other_modules();
    let err = fig9(&[runs()[0].clone(), diayn.clone()], &out, &config).unwrap_err();
    assert!(err.to_string().contains("diayn-c module") && err.to_string().contains("other-diayn"), "{err}");
    let err = fig9(&[runs()[0].clone(), beta.clone()], &out, &config).unwrap_err();
    assert!(err.to_string().contains("beta = 0.7") && err.to_string().contains("other-beta"), "{err}");
    let err = fig7_band(&[runs()[0].clone(), diayn.clone()], 20).unwrap_err();
    assert!(err.to_string().contains("method diayn-c, the first run's is cms-prl"), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Two tiny Cheetah pre-trainings that differ from [`runs`] in more than the activity set: a
/// DIAYN-C run (no h(z)) and a CMS-PRL run with β = 0.7.
fn other_modules() -> [PathBuf; 2] {
    let root = scratch("other");
    let mut beta = common::tiny_pretrain(Method::CmsPrl);
    beta.beta = 0.7;
    [("other-diayn", common::tiny_pretrain(Method::DiaynC)), ("other-beta", beta)].map(|(name, config)| {
        let dir = root.join(name);
        pretrain("cheetah", &config, &dir, false, &mut |_| Ok(())).unwrap();
        dir
    })
}

#[test]
fn the_figures_command_writes_every_figure() {
    let out = scratch("cli");
    let (a, b) = (runs()[0].to_str().unwrap(), runs()[1].to_str().unwrap());
    let args = [
        "figures",
        "--fig7-run",
        a,
        "--fig7-run",
        b,
        "--fig8",
        a,
        "--skills",
        "12",
        "--fig8-steps",
        "10",
        "--perplexity",
        "3",
        "--fig9",
        a,
        b,
        "--fig9-steps",
        "10",
        "--out",
    ];
    let result = std::process::Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(args).arg(&out).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&result.stdout), String::from_utf8_lossy(&result.stderr));
    assert!(result.status.success(), "{text}");
    for f in ["fig7-cheetah.png", "fig8-cheetah.png", "fig9-cheetah.png"] {
        assert!(out.join(f).is_file() && text.contains(f), "{f}: {text}");
    }
    let result =
        std::process::Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(["figures", "--out"]).arg(&out).output().unwrap();
    assert!(!result.status.success(), "a figure to draw is required");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_grid_gives_its_finished_cms_prl_pretraining_runs_by_robot() {
    let dir = scratch("grid");
    let file = dir.join("figs.toml");
    std::fs::write(
        &file,
        "name = \"figs\"\nrobots = [\"cheetah\"]\ntasks = [\"hurdles\"]\nmethods = [\"sac\", \"aps\", \"cms-prl\"]\n\
         pretrain_seeds = [0, 1, 2]\ntask_seeds = [0]\nprecision = \"f32\"\n[pretrain]\npreset = \"quick\"\nepisodes = 2\n",
    )
    .unwrap();
    let grid = cmsprl::experiment::Grid::load(&file, &dir.join("runs"), &dir.join("results")).unwrap();
    let root = dir.join("runs/grid-figs");
    // Seeds 0 and 1 have run; seed 2 is part-way (metrics, no finished module), which would cut
    // the others' curves to its length: left out and named. APS runs are not Fig. 7's.
    for p in 0..2 {
        grid.run_stage(grid.stage(&format!("pretrain-cheetah-cms-prl-p{p}")).unwrap(), &|_| {}).unwrap();
    }
    let partial = root.join("pretrain-cheetah-cms-prl-p2");
    std::fs::create_dir_all(&partial).unwrap();
    std::fs::copy(root.join("pretrain-cheetah-cms-prl-p0/metrics.csv"), partial.join("metrics.csv")).unwrap();
    std::fs::create_dir_all(root.join("pretrain-cheetah-aps-p0")).unwrap();
    std::fs::copy(runs()[0].join("metrics.csv"), root.join("pretrain-cheetah-aps-p0/metrics.csv")).unwrap();
    let found = cmsprl::experiment::fig7_grid_runs(&grid);
    let cheetah: Vec<PathBuf> = (0..2).map(|p| root.join(format!("pretrain-cheetah-cms-prl-p{p}"))).collect();
    assert_eq!(found.by_robot.into_iter().collect::<Vec<_>>(), vec![("cheetah".to_string(), cheetah)]);
    assert_eq!(found.missing, vec![partial]);
    // Without the run folders, the committed records are the finished runs.
    std::fs::remove_dir_all(dir.join("runs")).unwrap();
    let found = cmsprl::experiment::fig7_grid_runs(&grid);
    let records: Vec<PathBuf> =
        (0..2).map(|p| dir.join(format!("results/figs/pretrain-cheetah-cms-prl-p{p}"))).collect();
    assert_eq!(found.by_robot["cheetah"], records);
    std::fs::remove_dir_all(&dir).unwrap();
}
