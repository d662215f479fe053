//! `metrics.csv`: one row per episode, its columns the fields of the job's row type.
//!
//! A row type is a plain struct deriving `Serialize` whose fields are numbers, booleans, strings or
//! `Option`s of them; its field names are the header, in declaration order, and `None` is an empty
//! cell. So a column cannot be added to the header without being added to the rows, or the reverse.
//! Numbers are written with Rust's `Display` (shortest round-trip, no exponent).
//!
//! A fresh run starts the file anew. A resumed run keeps the rows written before its checkpoint: the
//! first new row drops every old row at or past its own episode, or where the row type counts no
//! episodes, its own first column's value (rows the interrupted run wrote after its last checkpoint,
//! which the resumed run writes again; by episode because they may differ, e.g. in their step
//! counts, when the binary changed between the two), and old rows under an
//! older, shorter header of this schema get empty cells for the new columns. Rows lost or changed
//! are refused, not skipped: where the row type counts episodes (an `episode` column), the rows kept
//! must be exactly episodes 0, 1, …, k − 1 for a resume whose first new row is episode k (the
//! checkpoint's), every first cell a number, so a cut, emptied or edited file is named with its row.

use std::fmt::Display;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::ser::{self, Impossible};

use super::RunError;

/// The header line of row type `R` (its field names, comma-separated).
pub fn csv_header<R: Serialize + Default>() -> String {
    let mut cells = CsvCells::default();
    R::default().serialize(&mut cells).expect("a row type is a flat struct");
    cells.names.join(",")
}

/// The CSV line of `row` (no newline).
pub fn csv_row<R: Serialize>(row: &R) -> Result<String, CsvError> {
    let mut cells = CsvCells::default();
    row.serialize(&mut cells)?;
    Ok(cells.values.join(","))
}

/// A row type that is not a flat struct of plain values.
#[derive(Debug, thiserror::Error)]
#[error("metrics row: {0}")]
pub struct CsvError(String);

impl ser::Error for CsvError {
    fn custom<T: Display>(msg: T) -> Self {
        CsvError(msg.to_string())
    }
}

/// A run folder's `metrics.csv`, written one row at a time (each row flushed).
pub struct MetricsFile<R> {
    path: PathBuf,
    header: String,
    /// Rows of the file being resumed, not yet reconciled with the first new row.
    resumed: Option<Vec<String>>,
    /// Opened to resume a run (its rows are checked against the first new row).
    resuming: bool,
    out: BufWriter<File>,
    row: PhantomData<fn(&R)>,
}

impl<R: Serialize + Default> MetricsFile<R> {
    /// Opens `path`: anew, or (with `resume`) keeping the rows of an existing file of this schema.
    /// A file of another schema is refused, naming it, and left as it was.
    pub fn open(path: &Path, resume: bool) -> Result<Self, RunError> {
        let io = RunError::io;
        let header = csv_header::<R>();
        let existing =
            if resume && path.exists() { fs::read_to_string(path).map_err(io(path))? } else { String::new() };
        // An empty file (a run stopped before its first row) resumes like a fresh one.
        let resumed = if existing.trim().is_empty() { None } else { Some(old_rows(path, &header, &existing)?) };
        let mut out = match resumed {
            Some(_) => BufWriter::new(OpenOptions::new().append(true).open(path).map_err(io(path))?),
            None => BufWriter::new(File::create(path).map_err(io(path))?),
        };
        if resumed.is_none() {
            writeln!(out, "{header}").and_then(|_| out.flush()).map_err(io(path))?;
        }
        Ok(Self { path: path.to_path_buf(), header, resumed, resuming: resume, out, row: PhantomData })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `row` (after reconciling a resumed file with it, the first time) and syncs it to disk
    /// (fdatasync, ≈ 0.2 ms here), so that a checkpoint saved after it never outlives its rows.
    pub fn write(&mut self, row: &R) -> Result<(), RunError> {
        let _span = super::profile::span(super::profile::Phase::Io);
        let path = self.path.clone();
        let line = csv_row(row).map_err(|e| RunError::Metrics { path: path.clone(), why: e.to_string() })?;
        let resumed = self.resumed.take();
        if self.resuming {
            self.resuming = false;
            check_resumed(&path, &self.header, resumed.as_deref().unwrap_or_default(), &line)?;
        }
        if let Some(old) = resumed {
            let mut text = format!("{}\n", self.header);
            for l in kept_rows(&self.header, &old, &line) {
                text.push_str(l);
                text.push('\n');
            }
            super::write_atomic(&self.path, |w| w.write_all(text.as_bytes()))?;
            self.out = BufWriter::new(OpenOptions::new().append(true).open(&path).map_err(RunError::io(&path))?);
        }
        writeln!(self.out, "{line}")
            .and_then(|_| self.out.flush())
            .and_then(|_| self.out.get_ref().sync_data())
            .map_err(RunError::io(&path))
    }
}

/// The column that counts episodes, if the row type has one.
fn episode_column(header: &str) -> Option<usize> {
    header.split(',').position(|c| c == "episode")
}

fn first_cell(l: &str) -> Option<f64> {
    l.split(',').next().and_then(|s| s.parse::<f64>().ok())
}

fn cell_u64(l: &str, col: usize) -> Option<u64> {
    l.split(',').nth(col).and_then(|s| s.parse::<u64>().ok())
}

/// The old rows a resumed file keeps before the run's first new row `line`: where rows count
/// episodes and `line` has one, every row not at or past its episode (a row whose episode cell is
/// not a number is kept, for [`check_resumed`] to name); elsewhere the rows whose first cell is
/// below `line`'s.
fn kept_rows<'a>(header: &str, old: &'a [String], line: &str) -> Vec<&'a String> {
    if let Some(col) = episode_column(header)
        && let Some(next) = cell_u64(line, col)
    {
        return old.iter().filter(|l| cell_u64(l, col).is_none_or(|e| e < next)).collect();
    }
    let key = first_cell(line);
    old.iter().filter(|l| matches!((first_cell(l), key), (Some(a), Some(b)) if a < b)).collect()
}

/// The rows of a resumed file against the run's first new row `line`: every first cell a number, and,
/// where the rows count episodes, the rows kept exactly episodes 0 … k − 1 (k the new row's
/// episode, the checkpoint's count). Rows are numbered as lines of the file (the header is 1).
fn check_resumed(path: &Path, header: &str, old: &[String], line: &str) -> Result<(), RunError> {
    let damaged = |why: String| RunError::Metrics { path: path.to_path_buf(), why };
    if let Some(i) = old.iter().position(|l| first_cell(l).is_none()) {
        let cell = old[i].split(',').next().unwrap_or_default();
        return Err(damaged(format!("row {}: first cell {cell:?} is not a number (the file was edited)", i + 2)));
    }
    let Some(col) = episode_column(header) else { return Ok(()) };
    let Some(next) = cell_u64(line, col) else { return Ok(()) };
    let kept = kept_rows(header, old, line);
    for (i, l) in kept.iter().enumerate() {
        if cell_u64(l, col) != Some(i as u64) {
            let found = l.split(',').nth(col).unwrap_or_default();
            return Err(damaged(format!(
                "row {}: episode {found:?} where episode {i} belongs (rows lost or edited); the checkpoint continues at episode {next}",
                i + 2
            )));
        }
    }
    if kept.len() as u64 != next {
        return Err(damaged(format!(
            "holds {} rows before episode {next}, the checkpoint's count: rows were lost (a cut or emptied file); \
             move the run folder aside and start it again, or restore the file",
            kept.len()
        )));
    }
    Ok(())
}

/// The rows of an existing file whose header is `header` or a prefix of it, padded to its width.
fn old_rows(path: &Path, header: &str, text: &str) -> Result<Vec<String>, RunError> {
    let damaged = |why: String| RunError::Metrics { path: path.to_path_buf(), why };
    let mut lines = text.lines();
    let old = lines.next().unwrap_or_default();
    let current: Vec<&str> = header.split(',').collect();
    let old_cols: Vec<&str> = old.split(',').collect();
    if old_cols.len() > current.len() || current[..old_cols.len()] != old_cols[..] {
        return Err(damaged(format!(
            "header `{old}` is not this version's metrics schema; move the file aside to resume"
        )));
    }
    let pad = ",".repeat(current.len() - old_cols.len());
    let rows: Vec<&str> = lines.filter(|l| !l.is_empty()).collect();
    let width = |l: &str| l.split(',').count();
    for (i, row) in rows.iter().enumerate() {
        // A crash mid-write can leave the last row torn: it is dropped (the resumed run writes it
        // again). A short row anywhere else is damage, and is said.
        if width(row) != old_cols.len() && i + 1 < rows.len() {
            return Err(damaged(format!("row {} has {} cells, the header {}", i + 2, width(row), old_cols.len())));
        }
    }
    let whole = rows.iter().filter(|l| width(l) == old_cols.len());
    Ok(whole.map(|l| format!("{l}{pad}")).collect())
}

/// The numbers of column `name` of a metrics file, row by row (empty when the file or the column
/// is absent; cells that are not numbers, such as an evaluation not run, are skipped).
pub fn column(csv: &Path, name: &str) -> Vec<f64> {
    let Ok(text) = fs::read_to_string(csv) else { return Vec::new() };
    let mut lines = text.lines();
    let Some(col) = lines.next().and_then(|h| h.split(',').position(|c| c == name)) else { return Vec::new() };
    lines.filter_map(|l| l.split(',').nth(col)?.parse::<f64>().ok()).collect()
}

/// A serializer that takes a flat struct apart into field names and cell texts.
#[derive(Default)]
struct CsvCells {
    names: Vec<String>,
    values: Vec<String>,
}

impl CsvCells {
    fn cell(&mut self, v: impl Display) -> Result<(), CsvError> {
        self.values.push(v.to_string());
        Ok(())
    }
}

fn not_flat<T>(what: &str) -> Result<T, CsvError> {
    Err(CsvError(format!("a {what} cannot be a CSV cell")))
}

impl ser::Serializer for &mut CsvCells {
    type Ok = ();
    type Error = CsvError;
    type SerializeSeq = Impossible<(), CsvError>;
    type SerializeTuple = Impossible<(), CsvError>;
    type SerializeTupleStruct = Impossible<(), CsvError>;
    type SerializeTupleVariant = Impossible<(), CsvError>;
    type SerializeMap = Impossible<(), CsvError>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), CsvError>;

    fn serialize_bool(self, v: bool) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_i8(self, v: i8) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_i16(self, v: i16) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_i32(self, v: i32) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_i64(self, v: i64) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_u8(self, v: u8) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_u16(self, v: u16) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_u32(self, v: u32) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_u64(self, v: u64) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_f32(self, v: f32) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_f64(self, v: f64) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_char(self, v: char) -> Result<(), CsvError> {
        self.cell(v)
    }
    fn serialize_str(self, v: &str) -> Result<(), CsvError> {
        if v.contains([',', '\n', '"']) {
            return not_flat("string with a comma, quote or newline");
        }
        self.cell(v)
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<(), CsvError> {
        not_flat("byte string")
    }
    fn serialize_none(self) -> Result<(), CsvError> {
        self.cell("")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<(), CsvError> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), CsvError> {
        self.cell("")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), CsvError> {
        self.cell("")
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, variant: &'static str) -> Result<(), CsvError> {
        self.cell(variant)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, v: &T) -> Result<(), CsvError> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), CsvError> {
        not_flat("enum variant with data")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, CsvError> {
        not_flat("sequence")
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, CsvError> {
        not_flat("tuple")
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, CsvError> {
        not_flat("tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, CsvError> {
        not_flat("tuple variant")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, CsvError> {
        not_flat("map")
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, CsvError> {
        if !self.names.is_empty() {
            return not_flat("nested struct");
        }
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, CsvError> {
        not_flat("struct variant")
    }
}

impl ser::SerializeStruct for &mut CsvCells {
    type Ok = ();
    type Error = CsvError;
    fn serialize_field<T: ?Sized + Serialize>(&mut self, key: &'static str, value: &T) -> Result<(), CsvError> {
        self.names.push(key.to_string());
        let before = self.values.len();
        value.serialize(&mut **self).map_err(|e| CsvError(format!("field {key}: {}", e.0)))?;
        if self.values.len() != before + 1 {
            return not_flat(&format!("field {key} that is not one value"));
        }
        Ok(())
    }
    fn end(self) -> Result<(), CsvError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, Default)]
    struct Row {
        step: u64,
        loss: f64,
        eval: Option<f64>,
    }

    #[derive(Serialize, Default)]
    struct Nested {
        inner: Vec<f64>,
    }

    fn row(step: u64) -> Row {
        Row { step, loss: 0.5, eval: None }
    }

    fn steps_in(path: &Path) -> Vec<u64> {
        let text = fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("step,loss,eval"));
        lines
            .map(|l| {
                assert_eq!(l.split(',').count(), 3, "row `{l}`");
                l.split(',').next().unwrap().parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn a_metrics_file_that_cannot_be_opened_names_its_path() {
        let dir = std::env::temp_dir().join(format!("cmsprl-run-metrics-io-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("plain-file");
        fs::write(&file, "x").unwrap();
        let path = file.join("metrics.csv");
        for resume in [false, true] {
            let err = MetricsFile::<Row>::open(&path, resume).err().expect("a file under a plain file").to_string();
            assert!(err.contains(&path.display().to_string()), "{err}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn header_and_cells_come_from_the_row_type() {
        assert_eq!(csv_header::<Row>(), "step,loss,eval");
        assert_eq!(csv_row(&Row { step: 3, loss: 1e-7, eval: Some(-2.5) }).unwrap(), "3,0.0000001,-2.5");
        assert_eq!(csv_row(&row(4)).unwrap(), "4,0.5,");
        assert!(csv_row(&Nested { inner: vec![1.0] }).unwrap_err().to_string().contains("inner"));
    }

    #[test]
    fn resumed_metrics_drop_rows_past_the_checkpoint_and_pad_old_schemas() {
        let dir = std::env::temp_dir().join(format!("cmsprl-run-metrics-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        let mut m = MetricsFile::<Row>::open(&path, false).unwrap();
        for s in [10, 20, 30, 40] {
            m.write(&row(s)).unwrap();
        }
        drop(m);
        // The interrupted run checkpointed after step 20: the resumed run writes 30 again.
        let mut m = MetricsFile::<Row>::open(&path, true).unwrap();
        m.write(&row(30)).unwrap();
        m.write(&row(40)).unwrap();
        drop(m);
        assert_eq!(steps_in(&path), vec![10, 20, 30, 40]);

        // A torn last row (a crash while writing it) is dropped; a short row before it is an error.
        fs::write(&path, "step,loss,eval\n10,0.5,\n20,0.5,\n30,0.").unwrap();
        let mut m = MetricsFile::<Row>::open(&path, true).unwrap();
        m.write(&row(30)).unwrap();
        drop(m);
        assert_eq!(steps_in(&path), vec![10, 20, 30]);
        fs::write(&path, "step,loss,eval\n10,0.5\n20,0.5,\n").unwrap();
        let err = MetricsFile::<Row>::open(&path, true).err().expect("a short row");
        assert!(err.to_string().contains("row 2 has 2 cells"), "{err}");

        // A file from an older version whose header is a prefix of today's is padded.
        fs::write(&path, "step,loss\n10,0\n20,0\n").unwrap();
        let mut m = MetricsFile::<Row>::open(&path, true).unwrap();
        m.write(&row(20)).unwrap();
        drop(m);
        assert_eq!(steps_in(&path), vec![10, 20]);

        // Another schema is refused, naming the file, and the file is left as it was.
        fs::write(&path, "episode,fusion_return\n1,2\n").unwrap();
        let err = MetricsFile::<Row>::open(&path, true).err().expect("foreign header");
        assert!(err.to_string().contains("metrics.csv"), "{err}");
        assert_eq!(fs::read_to_string(&path).unwrap(), "episode,fusion_return\n1,2\n");
        // An empty file resumes as a fresh one; without resume the file starts anew.
        fs::write(&path, "").unwrap();
        let mut m = MetricsFile::<Row>::open(&path, true).unwrap();
        m.write(&row(10)).unwrap();
        drop(m);
        assert_eq!(steps_in(&path), vec![10]);
        let mut m = MetricsFile::<Row>::open(&path, false).unwrap();
        m.write(&row(10)).unwrap();
        drop(m);
        assert_eq!(steps_in(&path), vec![10]);
        // A first cell that is not a number is an edit, named with its row, not a row to skip.
        fs::write(&path, "step,loss,eval\n10,0.5,\nx20,0.5,\n30,0.5,\n").unwrap();
        let err = MetricsFile::<Row>::open(&path, true).unwrap().write(&row(40)).unwrap_err().to_string();
        assert!(err.contains("metrics.csv") && err.contains("row 3") && err.contains("\"x20\""), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_metrics_file_from_before_blowups_were_counted_resumes() {
        // `physics_blowups` came last, so an older run's header is a prefix of today's: its rows are
        // kept, the new cell empty, and the rows count as the checkpoint's episodes.
        use crate::rl::EpisodeRow;
        let header = csv_header::<EpisodeRow>();
        assert!(csv_header::<crate::skills::PretrainRow>().ends_with(",physics_blowups"));
        let old = header.strip_suffix(",physics_blowups").expect("the new column is last");
        let dir = std::env::temp_dir().join(format!("cmsprl-run-metrics-blowups-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        let mut m = MetricsFile::<EpisodeRow>::open(&path, false).unwrap();
        for episode in 0..2 {
            m.write(&EpisodeRow { step: 10 * (episode + 1), episode, ..EpisodeRow::default() }).unwrap();
        }
        drop(m);
        let text = fs::read_to_string(&path).unwrap();
        let rows: Vec<&str> = text.lines().skip(1).map(|l| l.rsplit_once(',').unwrap().0).collect();
        fs::write(&path, format!("{old}\n{}\n", rows.join("\n"))).unwrap();
        let mut m = MetricsFile::<EpisodeRow>::open(&path, true).unwrap();
        m.write(&EpisodeRow { step: 30, episode: 2, physics_blowups: 1, ..EpisodeRow::default() }).unwrap();
        drop(m);
        let text = fs::read_to_string(&path).unwrap();
        let last: Vec<&str> = text.lines().map(|l| l.rsplit(',').next().unwrap()).collect();
        assert_eq!(last, ["physics_blowups", "", "", "1"], "{text}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[derive(Serialize, Default)]
    struct EpisodeRow {
        step: u64,
        episode: u64,
    }

    #[test]
    fn a_resume_refuses_rows_lost_or_edited_before_its_checkpoint() {
        let dir = std::env::temp_dir().join(format!("cmsprl-run-metrics-lost-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        let write_rows = |n: u64| {
            let mut m = MetricsFile::<EpisodeRow>::open(&path, false).unwrap();
            for e in 0..n {
                m.write(&EpisodeRow { step: 100 * (e + 1), episode: e }).unwrap();
            }
        };
        // The checkpoint is at 6 episodes (step 600); the interrupted run wrote 8 rows.
        let resume = || MetricsFile::<EpisodeRow>::open(&path, true)?.write(&EpisodeRow { step: 700, episode: 6 });
        write_rows(8);
        resume().unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 1 + 7, "episodes 0–5 kept, 6 written again:\n{text}");
        // Resumed by another binary, episode 6 ends at another step than the interrupted run's
        // (here later than its episode 7 did): the rows are still kept by episode.
        write_rows(8);
        MetricsFile::<EpisodeRow>::open(&path, true).unwrap().write(&EpisodeRow { step: 850, episode: 6 }).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        let episodes: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
        assert_eq!(episodes, ["0", "1", "2", "3", "4", "5", "6"], "{text}");
        assert!(text.ends_with("850,6\n"), "{text}");
        let rows = |keep: &dyn Fn(usize) -> bool| {
            write_rows(8);
            let text = fs::read_to_string(&path).unwrap();
            let kept: Vec<&str> = text.lines().enumerate().filter(|(i, _)| keep(*i)).map(|(_, l)| l).collect();
            fs::write(&path, kept.join("\n") + "\n").unwrap();
        };
        // Cut to 3 rows, a row missing in the middle, emptied, removed: each refused, naming the file.
        for (damage, want) in [
            (&(|i: usize| i <= 3) as &dyn Fn(usize) -> bool, "holds 3 rows before episode 6"),
            (&|i: usize| i != 3, "row 4: episode \"3\" where episode 2 belongs"),
            (&|_| false, "holds 0 rows before episode 6"),
        ] {
            rows(damage);
            let err = resume().unwrap_err().to_string();
            assert!(err.contains("metrics.csv") && err.contains(want), "{want}: {err}");
        }
        fs::remove_file(&path).unwrap();
        let err = resume().unwrap_err().to_string();
        assert!(err.contains("holds 0 rows before episode 6"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
