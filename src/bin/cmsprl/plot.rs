//! `plot`: a run's standard charts, or chosen columns of its metrics.csv.

use std::path::PathBuf;

use cmsprl::report::plot::plot_csv;

use crate::args::{CliResult, print_plots};

#[derive(clap::Args)]
pub struct PlotArgs {
    #[arg(long)]
    pub run: PathBuf,
    /// The x column for `--y` charts (default: the file's first column).
    #[arg(long, requires = "y")]
    pub x: Option<String>,
    /// Columns to plot against x; without any, the run's standard charts are written.
    #[arg(long)]
    pub y: Vec<String>,
    /// Output PNG for `--y` charts (default: <run>/<first y>.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn plot(args: PlotArgs) -> CliResult {
    if args.y.is_empty() {
        return print_plots(&args.run);
    }
    let csv = args.run.join("metrics.csv");
    let out = args.out.unwrap_or_else(|| args.run.join(format!("{}.png", args.y[0])));
    let ys: Vec<&str> = args.y.iter().map(String::as_str).collect();
    let title = format!("{}: {}", args.run.display(), ys.join(", "));
    println!("plot: {}", plot_csv(&csv, args.x.as_deref(), &ys, &title, &out)?.display());
    Ok(())
}
