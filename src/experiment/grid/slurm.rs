//! The grid as Slurm batch scripts: one sbatch array per stage kind, chained by dependency.

use std::path::{Path, PathBuf};

use super::{Grid, Stage};
use crate::experiment::ExperimentError;

impl Grid {
    /// Writes the grid as Slurm batch scripts into `dir`: one sbatch array per stage kind
    /// (`pretrain.sbatch`, `task.sbatch`, `eval.sbatch`, the stage ids of each in `stages-<kind>.txt`)
    /// and `submit.sh`, which submits them chained with `--dependency=afterok`. Each array task runs
    /// `<binary> grid <grid file> --only <stage>` in `workdir`; its time limit is 1.5 × the longest
    /// estimate of its array plus 10 minutes, its CPUs the grid's threads.
    pub fn slurm(&self, dir: &Path, binary: &Path, workdir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |e: std::io::Error| ExperimentError::File { path, why: e.to_string() }
        };
        std::fs::create_dir_all(dir.join("logs")).map_err(io(dir))?;
        let grid_file = self.path.canonicalize().unwrap_or_else(|_| self.path.clone());
        let dir_abs = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        let mut written = Vec::new();
        let mut arrays = Vec::new();
        for kind in ["pretrain", "task", "eval"] {
            let stages: Vec<&Stage> = self.stages.iter().filter(|s| s.id.starts_with(&format!("{kind}-"))).collect();
            if stages.is_empty() {
                continue;
            }
            let ids: String = stages.iter().map(|s| format!("{}\n", s.id)).collect();
            let list = dir.join(format!("stages-{kind}.txt"));
            std::fs::write(&list, ids).map_err(io(&list))?;
            let longest = stages.iter().map(|s| self.estimate_seconds(s)).fold(0.0, f64::max);
            let limit = slurm_time(longest * 1.5 + 600.0);
            let script = format!(
                "#!/bin/bash\n\
                 #SBATCH --job-name=cmsprl-{name}-{kind}\n\
                 #SBATCH --array=1-{n}\n\
                 #SBATCH --cpus-per-task={threads}\n\
                 #SBATCH --mem=4G\n\
                 #SBATCH --time={limit}\n\
                 #SBATCH --output={logs}/{kind}-%a.out\n\
                 set -euo pipefail\n\
                 cd '{workdir}'\n\
                 STAGE=$(sed -n \"${{SLURM_ARRAY_TASK_ID}}p\" '{list}')\n\
                 exec '{binary}' grid '{grid}' --only \"$STAGE\"\n",
                name = self.file.name,
                n = stages.len(),
                threads = self.file.threads,
                logs = dir_abs.join("logs").display(),
                workdir = workdir.display(),
                list = dir_abs.join(format!("stages-{kind}.txt")).display(),
                binary = binary.display(),
                grid = grid_file.display(),
            );
            let path = dir.join(format!("{kind}.sbatch"));
            std::fs::write(&path, script).map_err(io(&path))?;
            written.extend([list, path]);
            arrays.push(kind);
        }
        let mut submit = String::from(
            "#!/bin/bash\n# Submits the grid's stage arrays, each after the one before has succeeded.\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
        );
        let mut previous: Option<&str> = None;
        for kind in &arrays {
            // A failed stage cancels what waits on it instead of leaving it pending for ever.
            let after =
                previous.map_or(String::new(), |p| format!(" --dependency=afterok:${p}_job --kill-on-invalid-dep=yes"));
            submit.push_str(&format!("{kind}_job=$(sbatch --parsable{after} {kind}.sbatch)\n"));
            submit.push_str(&format!("echo \"{kind}: job ${kind}_job\"\n"));
            previous = Some(kind);
        }
        let path = dir.join("submit.sh");
        std::fs::write(&path, submit).map_err(io(&path))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
        }
        written.push(path);
        Ok(written)
    }
}

/// Seconds as Slurm's `--time`: `h:mm:ss`, or `d-hh:mm:ss` from a day on.
pub(super) fn slurm_time(seconds: f64) -> String {
    let s = seconds.max(60.0).ceil() as u64;
    let (d, h, m, s) = (s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 { format!("{d}-{h:02}:{m:02}:{s:02}") } else { format!("{h}:{m:02}:{s:02}") }
}
