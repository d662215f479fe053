//! `grid` (run, resume or plan a results grid, or export it for Slurm) and `table` (Tables 3 and 4
//! from its evaluations).

use std::path::{Path, PathBuf};

use cmsprl::experiment::{Grid, tables};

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
}

#[derive(clap::Args)]
pub struct TableArgs {
    /// The grid file whose evaluations fill the tables.
    pub file: PathBuf,
    /// Where table3.{md,csv} and table4.{md,csv} go.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Leave out the random-policy floor (it rolls out each row's task).
    #[arg(long)]
    pub no_random: bool,
}

pub fn grid(args: GridArgs) -> CliResult {
    let grid = Grid::load(&args.file, Path::new("runs"))?;
    let log = |line: &str| eprintln!("[grid {}] {line}", grid.file.name);
    if args.dry_run {
        print!("{}", grid.plan());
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
    let grid = Grid::load(&args.file, Path::new("runs"))?;
    let random = (!args.no_random).then_some(grid.file.eval_episodes);
    let tables = tables(&grid, random)?;
    for path in tables.write(&args.out)? {
        println!("wrote {}", path.display());
    }
    print!("{}\n{}", tables.table3.markdown(&tables.caption), tables.table4.markdown(&tables.caption));
    Ok(())
}
