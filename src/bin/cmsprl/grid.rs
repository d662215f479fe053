//! `grid` (run, resume or plan a results grid, or export it for Slurm) and `table` (Tables 3 and 4
//! from its evaluations).

use std::path::{Path, PathBuf};

use cmsprl::experiment::{Grid, tables};
use cmsprl::run::folder::RUNS_DIR;

use crate::args::CliResult;

#[derive(clap::Args)]
pub struct GridArgs {
    /// The grid file (grids/<name>.toml).
    pub file: PathBuf,
    /// Print the plan (every stage, its status and estimated wall time) and run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Stages side by side.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Run this one stage only (its dependencies must be done): what a Slurm array task runs.
    #[arg(long)]
    pub only: Option<String>,
    /// Write the grid as chained sbatch arrays into DIR instead of running it (`--export slurm DIR`).
    #[arg(long, num_args = 2, value_names = ["KIND", "DIR"])]
    pub export: Option<Vec<String>>,
    /// Only these of the file's robots (comma-separated); stage ids and records are the whole grid's.
    #[arg(long, value_delimiter = ',')]
    pub robots: Option<Vec<String>>,
    /// Only these of the file's tasks.
    #[arg(long, value_delimiter = ',')]
    pub tasks: Option<Vec<String>>,
    /// Only these of the file's methods (sac, aps, diayn-c, cms-prl, no-sd, no-activity-reward).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
}

#[derive(clap::Args)]
pub struct TableArgs {
    /// The grid files whose evaluations fill the tables (one row per robot × task of each), read
    /// from their runs on this machine or their committed records under results/.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Where table3.{md,csv} and table4.{md,csv} go (default: results/<grid> for one grid file,
    /// results for several).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite tables there that have more filled cells than these.
    #[arg(long)]
    pub force: bool,
    /// Leave out the random-policy floor (it rolls out each row's task).
    #[arg(long)]
    pub no_random: bool,
}

pub fn grid(args: GridArgs) -> CliResult {
    let grid = Grid::load(&args.file, Path::new(RUNS_DIR), Path::new("results"))?;
    let grid = grid.select(args.robots.as_deref(), args.tasks.as_deref(), args.methods.as_deref())?;
    let log = |line: &str| eprintln!("[grid {}] {line}", grid.file.name);
    if args.dry_run {
        print!("{}", grid.plan(args.jobs));
        return Ok(());
    }
    if let Some(export) = &args.export {
        let [kind, dir] = &export[..] else { unreachable!("clap gives two values") };
        if kind != "slurm" {
            return Err(format!("--export {kind}: only `slurm` is supported").into());
        }
        let binary = std::env::current_exe()?;
        let workdir = std::env::current_dir()?;
        for path in grid.slurm(Path::new(dir), &binary, &workdir)? {
            println!("wrote {}", path.display());
        }
        return Ok(());
    }
    if let Some(id) = &args.only {
        let stage = grid.stage(id).ok_or_else(|| format!("{}: no stage {id} (see --dry-run)", args.file.display()))?;
        grid.run_stage(stage, &log)?;
        return Ok(());
    }
    grid.run(args.jobs, &log)?;
    println!("grid {}: every stage done ({} stages in {})", grid.file.name, grid.stages.len(), grid.root.display());
    Ok(())
}

pub fn table(args: TableArgs) -> CliResult {
    let grids = args
        .files
        .iter()
        .map(|f| Grid::load(f, Path::new(RUNS_DIR), Path::new("results")))
        .collect::<Result<Vec<_>, _>>()?;
    let random = (!args.no_random).then(|| grids.iter().map(|g| g.file.eval_episodes).max().unwrap_or(50));
    let tables = tables(&grids, random)?;
    let out = match (&args.out, &grids[..]) {
        (Some(out), _) => out.clone(),
        (None, [one]) => one.records.clone(),
        (None, _) => PathBuf::from("results"),
    };
    for path in tables.write(&out, args.force)? {
        println!("wrote {}", path.display());
    }
    print!("{}\n{}", tables.table3.markdown(&tables.caption), tables.table4.markdown(&tables.caption));
    Ok(())
}
