//! Task files (`tasks/*.toml`): a task's geometry ranges, counts and thresholds, with per-robot
//! overrides. A new variant of a task is a new file, not new code.
//!
//! A file is read as a TOML table; `[overrides.<robot>]` tables are merged over the base for that
//! robot, and the result is decoded into the task's typed parameters (unknown keys are errors) and
//! validated. Every error names the file, the key and the value.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::physics::ContactRule;
use serde::Deserialize;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TaskError {
    #[error("{path}: cannot read: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Toml { path: PathBuf, message: String },
    #[error("{path}: {key} = {value}: {why}")]
    Field { path: PathBuf, key: String, value: String, why: String },
    #[error("{path}: task {task} does not apply to robot {robot} (it applies to {applies_to:?})")]
    WrongRobot { path: PathBuf, task: String, robot: String, applies_to: Vec<String> },
    #[error("unknown task {0:?} (built in: hurdles, limbos, gaps, stairs, vtrack, goals; or give a path to a .toml)")]
    UnknownTask(String),
}

/// A closed interval [lo, hi] to draw uniformly from.
pub type Range = [f64; 2];

/// The built-in task files, embedded so an embedding program needs no files.
const BUILTIN: [(&str, &str); 6] = [
    ("hurdles", include_str!("../../tasks/hurdles.toml")),
    ("limbos", include_str!("../../tasks/limbos.toml")),
    ("gaps", include_str!("../../tasks/gaps.toml")),
    ("stairs", include_str!("../../tasks/stairs.toml")),
    ("vtrack", include_str!("../../tasks/vtrack.toml")),
    ("goals", include_str!("../../tasks/goals.toml")),
];

pub const BUILTIN_TASKS: [&str; 6] = ["hurdles", "limbos", "gaps", "stairs", "vtrack", "goals"];

/// The built-in task files' digests ([`TaskSpec::content_digest`]) as they read when run records
/// began to carry a task digest (2026-12-22): a record without one ran its built-in task as it read
/// then, which for Gaps is not as it reads now (docs/runs.md "Records from before a field").
const BUILTIN_DIGESTS_BEFORE_RECORDED: [(&str, &str); 6] = [
    ("hurdles", "tasks/hurdles.toml crc32 b6f79caf"),
    ("limbos", "tasks/limbos.toml crc32 f1146e20"),
    ("gaps", "tasks/gaps.toml crc32 0e47a54b"),
    ("stairs", "tasks/stairs.toml crc32 8dc51d29"),
    ("vtrack", "tasks/vtrack.toml crc32 707116d2"),
    ("goals", "tasks/goals.toml crc32 0926c3f0"),
];

/// The most obstacles (hurdles, bars, gaps, steps) one course may hold: each is a collider, and a
/// file whose spacing and extent ask for millions would take the machine's memory.
pub const MAX_OBSTACLES: usize = 10_000;
/// The longest episode a task file may ask for, in control steps.
pub const MAX_EPISODE_STEPS: usize = 1_000_000;
/// The largest magnitude of any length, position or speed in a task file (m, m/s, rad), and of a
/// course's extent: beyond it f32 observations lose the centimetre.
pub const MAX_MAGNITUDE: f64 = 1.0e4;
/// The smallest size a range of sizes may draw (m): a spacing below the rounding step of the
/// positions it is added to would never advance a course.
pub const MIN_SIZE: f64 = 1.0e-3;

/// Obstacles spaced along x: the first at `first_base + U(spacing)`, each next `U(spacing)` further,
/// up to `course_end`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spacing {
    pub first_base: f64,
    pub spacing: Range,
    pub course_end: f64,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HurdlesParams {
    /// Where the obstacles stand along x (the `[layout]` table).
    pub layout: Spacing,
    /// h: the box's half-height; its centre is at h/2 + 0.01, so its top is at 1.5 h + 0.01 (bisk).
    pub height: Range,
    pub half_size_x: f64,
    pub half_size_y: f64,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimbosParams {
    /// Where the obstacles stand along x (the `[layout]` table).
    pub layout: Spacing,
    /// Height of the bar's bottom above the floor, m.
    pub bottom: Range,
    pub radius: f64,
    pub half_length_y: f64,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GapsParams {
    /// Start platform x extent [start, end] (top at z = 0).
    pub start_platform: Range,
    pub gap: Range,
    pub platform: Range,
    pub course_end: f64,
    /// Height of the lava's top (below the platforms' z = 0).
    pub lava_top: f64,
    /// Thickness of platforms and lava slabs, m.
    pub thickness: f64,
    /// Which contacts with lava end an episode: `touching` (default) or `predicted`, rapier's
    /// speculative contacts up to 5 cm away too, the rule of the Gaps runs before 2026-12-25.
    #[serde(default)]
    pub lava_contact: ContactRule,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StairsParams {
    /// x where the first step begins.
    pub start: f64,
    /// Steps up (and as many down).
    pub steps: usize,
    /// Rise per step, m: step i (0-based) of the way up has its top at rise · (i + 1).
    pub rise: f64,
    pub step_length: Range,
    pub landing_length: f64,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VTrackParams {
    /// Target forward speed range, m/s.
    pub speed: Range,
    /// Control steps between target changes.
    pub change_every: usize,
    /// |v_x − v*| at or below this pays +1, m/s.
    pub tolerance: f64,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GoalsParams {
    /// Distance of a new target from the torso, m.
    pub distance: Range,
    /// Half-angle of the heading cone new targets appear in (3D robots), rad.
    pub heading_half_angle: f64,
    /// Speed of moving targets (every other one), m/s.
    pub drift_speed: f64,
    /// Horizontal distance from the COM at which a target is reached, m.
    pub reach: f64,
}

/// A task's kind and parameters, after overrides for one robot.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskKind {
    Hurdles(HurdlesParams),
    Limbos(LimbosParams),
    Gaps(GapsParams),
    Stairs(StairsParams),
    VTrack(VTrackParams),
    Goals(GoalsParams),
}

/// A task file resolved for one robot.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    pub name: String,
    pub source: PathBuf,
    /// Control steps per episode.
    pub episode_steps: usize,
    /// Course corridor: walls at y = ±wall_y and x = wall_x_back (3D robots only).
    pub wall_y: f64,
    pub wall_x_back: f64,
    pub kind: TaskKind,
}

/// The common keys of every task file.
#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    name: String,
    kind: String,
    robots: Vec<String>,
    episode_steps: usize,
    wall_y: f64,
    wall_x_back: f64,
}

const HEADER_KEYS: [&str; 6] = ["name", "kind", "robots", "episode_steps", "wall_y", "wall_x_back"];

impl TaskSpec {
    /// A built-in task by name, or a path to a task file, resolved for `robot`.
    pub fn load(name_or_path: &str, robot: &str) -> Result<Self, TaskError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_str(text, &PathBuf::from(format!("tasks/{name}.toml")), robot);
        }
        let path = Path::new(name_or_path);
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(path)
                .map_err(|e| TaskError::Io { path: path.to_path_buf(), message: e.to_string() })?;
            return Self::from_str(&text, path, robot);
        }
        Err(TaskError::UnknownTask(name_or_path.to_string()))
    }

    /// The content of the task file `name_or_path` names (a built-in one as this build carries it),
    /// as a run's identity records it ([`crate::run::files_digest`]), so that a task file edited in
    /// place is another task to a resume.
    pub fn content_digest(name_or_path: &str) -> Result<String, TaskError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Ok(crate::run::files_digest([(format!("tasks/{name}.toml"), text.as_bytes())]));
        }
        let path = Path::new(name_or_path);
        let bytes =
            std::fs::read(path).map_err(|e| TaskError::Io { path: path.to_path_buf(), message: e.to_string() })?;
        Ok(crate::run::files_digest([(path.display().to_string(), &bytes[..])]))
    }

    /// The task digest a run record without one stands for: a built-in task's file as it read
    /// before records carried digests; `None` for a task file of the user's, whose content then no
    /// record kept.
    pub fn digest_before_recorded(name_or_path: &str) -> Option<&'static str> {
        BUILTIN_DIGESTS_BEFORE_RECORDED.iter().find(|(n, _)| *n == name_or_path).map(|(_, digest)| *digest)
    }

    /// The robots a built-in or file task applies to.
    pub fn robots_of(name_or_path: &str) -> Result<Vec<String>, TaskError> {
        let (text, path) = match BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            Some((name, text)) => (text.to_string(), PathBuf::from(format!("tasks/{name}.toml"))),
            None => {
                let path = PathBuf::from(name_or_path);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| TaskError::Io { path: path.clone(), message: e.to_string() })?;
                (text, path)
            }
        };
        let table: toml::Table =
            toml::from_str(&text).map_err(|e| TaskError::Toml { path: path.clone(), message: e.to_string() })?;
        let header = header(&table, &path)?;
        Ok(header.robots)
    }

    /// Parses task-file text for `robot`; `path` names the source in errors. The file is checked
    /// for every robot it applies to, so a bad override shows whichever robot loads it first.
    pub fn from_str(text: &str, path: &Path, robot: &str) -> Result<Self, TaskError> {
        let toml_err = |message: String| TaskError::Toml { path: path.to_path_buf(), message };
        let table: toml::Table = toml::from_str(text).map_err(|e| toml_err(e.to_string()))?;
        let header = header(&table, path)?;
        if !header.robots.iter().any(|r| r == robot) {
            return Err(TaskError::WrongRobot {
                path: path.to_path_buf(),
                task: header.name,
                robot: robot.to_string(),
                applies_to: header.robots,
            });
        }
        for other in header.robots.iter().filter(|r| *r != robot) {
            Self::for_robot(&table, header.clone(), path, other)?;
        }
        Self::for_robot(&table, header, path, robot)
    }

    /// The task file's `table` (its `header` read) as it stands for `robot`: its overrides applied,
    /// decoded and checked. An error in an overridden value names the override.
    fn for_robot(table: &toml::Table, header: Header, path: &Path, robot: &str) -> Result<Self, TaskError> {
        let toml_err = |message: String| TaskError::Toml { path: path.to_path_buf(), message };
        let mut overridden: Vec<String> = Vec::new();
        let mut params = table.clone();
        for k in HEADER_KEYS {
            params.remove(k);
        }
        let overrides = params.remove("overrides");
        if let Some(overrides) = overrides {
            let toml::Value::Table(per_robot) = overrides else {
                return Err(field(path, "overrides", &overrides.to_string(), "must be a table of robot tables"));
            };
            for (r, o) in &per_robot {
                if !header.robots.contains(r) {
                    return Err(field(path, &format!("overrides.{r}"), r, "names a robot the task does not apply to"));
                }
                let toml::Value::Table(o) = o else {
                    return Err(field(path, &format!("overrides.{r}"), &o.to_string(), "must be a table"));
                };
                if r == robot {
                    for (k, v) in o {
                        let Some(slot) = params.get_mut(k) else {
                            return Err(field(
                                path,
                                &format!("overrides.{r}.{k}"),
                                &v.to_string(),
                                "overrides a key the task does not have",
                            ));
                        };
                        override_value(slot, v, &format!("overrides.{r}.{k}")).map_err(|(key, value)| {
                            field(path, &key, &value, "overrides a key the task does not have")
                        })?;
                        overridden.push(k.clone());
                    }
                }
            }
        }
        // Decoding re-serialised text (not the table) keeps the key and value in the error message.
        let text = toml::to_string(&params).map_err(|e| toml_err(e.to_string()))?;
        let decode_err = |e: toml::de::Error| toml_err(format!("after applying overrides for {robot}: {e}"));
        let kind = match header.kind.as_str() {
            "hurdles" => TaskKind::Hurdles(toml::from_str(&text).map_err(decode_err)?),
            "limbos" => TaskKind::Limbos(toml::from_str(&text).map_err(decode_err)?),
            "gaps" => TaskKind::Gaps(toml::from_str(&text).map_err(decode_err)?),
            "stairs" => TaskKind::Stairs(toml::from_str(&text).map_err(decode_err)?),
            "vtrack" => TaskKind::VTrack(toml::from_str(&text).map_err(decode_err)?),
            "goals" => TaskKind::Goals(toml::from_str(&text).map_err(decode_err)?),
            other => {
                return Err(field(
                    path,
                    "kind",
                    other,
                    "unknown task kind (hurdles, limbos, gaps, stairs, vtrack, goals)",
                ));
            }
        };
        let spec = TaskSpec {
            name: header.name,
            source: path.to_path_buf(),
            episode_steps: header.episode_steps,
            wall_y: header.wall_y,
            wall_x_back: header.wall_x_back,
            kind,
        };
        spec.validate().map_err(|e| match e {
            // A value this robot's override set is the override's mistake, not the base key's.
            TaskError::Field { path, key, value, why }
                if overridden.iter().any(|k| key == *k || key.starts_with(&format!("{k}."))) =>
            {
                TaskError::Field { path, key: format!("overrides.{robot}.{key}"), value, why }
            }
            e => e,
        })?;
        Ok(spec)
    }

    fn validate(&self) -> Result<(), TaskError> {
        let p = &self.source;
        if !(1..=MAX_EPISODE_STEPS).contains(&self.episode_steps) {
            let why = format!("must be between 1 and {MAX_EPISODE_STEPS}");
            return Err(field(p, "episode_steps", &self.episode_steps.to_string(), &why));
        }
        positive(p, "wall_y", self.wall_y)?;
        finite(p, "wall_x_back", self.wall_x_back)?;
        match &self.kind {
            TaskKind::Hurdles(h) => {
                spacing(p, &h.layout)?;
                range(p, "height", h.height, true)?;
                positive(p, "half_size_x", h.half_size_x)?;
                positive(p, "half_size_y", h.half_size_y)?;
            }
            TaskKind::Limbos(l) => {
                spacing(p, &l.layout)?;
                range(p, "bottom", l.bottom, true)?;
                positive(p, "radius", l.radius)?;
                positive(p, "half_length_y", l.half_length_y)?;
            }
            TaskKind::Gaps(g) => {
                range(p, "start_platform", g.start_platform, false)?;
                // Not a range to draw from but the platform's extent, under the robot's start at x = 0.
                let [s0, s1] = g.start_platform;
                if !(s0 < 0.0 && s1 > 0.0) {
                    let why = "must reach from behind x = 0 (where the robot starts) to ahead of it";
                    return Err(field(p, "start_platform", &format!("[{s0}, {s1}]"), why));
                }
                range(p, "gap", g.gap, true)?;
                range(p, "platform", g.platform, true)?;
                finite(p, "course_end", g.course_end)?;
                if g.course_end <= s1 {
                    let why = format!("must be beyond the start platform's end (x = {s1}): a course of no gaps");
                    return Err(field(p, "course_end", &g.course_end.to_string(), &why));
                }
                let per_gap = g.gap[0] + g.platform[0];
                obstacle_count(p, "course_end", g.course_end, (g.course_end - g.start_platform[1]) / per_gap)?;
                if g.lava_top >= 0.0 || !g.lava_top.is_finite() || g.lava_top < -MAX_MAGNITUDE {
                    return Err(field(
                        p,
                        "lava_top",
                        &g.lava_top.to_string(),
                        &format!("must be below the platforms' top (z = 0), and above -{MAX_MAGNITUDE}"),
                    ));
                }
                positive(p, "thickness", g.thickness)?;
            }
            TaskKind::Stairs(s) => {
                finite(p, "start", s.start)?;
                if !(1..=MAX_OBSTACLES / 2).contains(&s.steps) {
                    let why = format!("must be between 1 and {} (as many steps down follow)", MAX_OBSTACLES / 2);
                    return Err(field(p, "steps", &s.steps.to_string(), &why));
                }
                positive(p, "rise", s.rise)?;
                range(p, "step_length", s.step_length, true)?;
                positive(p, "landing_length", s.landing_length)?;
                let extent = s.start + 2.0 * s.steps as f64 * s.step_length[1] + s.landing_length;
                let height = s.rise * s.steps as f64;
                if extent > MAX_MAGNITUDE || height > MAX_MAGNITUDE {
                    let why = format!(
                        "make a flight reaching x = {extent:.0} m and z = {height:.0} m; a course stays within {MAX_MAGNITUDE} m"
                    );
                    return Err(field(p, "steps", &s.steps.to_string(), &why));
                }
            }
            TaskKind::VTrack(v) => {
                range(p, "speed", v.speed, false)?;
                if v.change_every == 0 {
                    return Err(field(p, "change_every", "0", "must be at least 1"));
                }
                positive(p, "tolerance", v.tolerance)?;
            }
            TaskKind::Goals(g) => {
                range(p, "distance", g.distance, true)?;
                positive(p, "heading_half_angle", g.heading_half_angle)?;
                if !(g.drift_speed.is_finite() && (0.0..=MAX_MAGNITUDE).contains(&g.drift_speed)) {
                    let why = format!("must be a number from 0 to {MAX_MAGNITUDE}");
                    return Err(field(p, "drift_speed", &g.drift_speed.to_string(), &why));
                }
                positive(p, "reach", g.reach)?;
            }
        }
        Ok(())
    }
}

fn header(table: &toml::Table, path: &Path) -> Result<Header, TaskError> {
    let mut h = toml::Table::new();
    for k in HEADER_KEYS {
        match table.get(k) {
            Some(v) => {
                h.insert(k.to_string(), v.clone());
            }
            None => return Err(field(path, k, "(missing)", "is required")),
        }
    }
    let toml_err = |message: String| TaskError::Toml { path: path.to_path_buf(), message };
    let text = toml::to_string(&h).map_err(|e| toml_err(e.to_string()))?;
    let header: Header = toml::from_str(&text).map_err(|e: toml::de::Error| toml_err(e.to_string()))?;
    // A mangled list (empty, a blank or repeated name) is the file's mistake, not a robot's.
    let robots = || format!("{:?}", header.robots);
    if header.robots.is_empty() {
        return Err(field(path, "robots", &robots(), "must name at least one robot"));
    }
    if let Some(r) = header.robots.iter().find(|r| r.trim().is_empty() || r.trim() != r.as_str()) {
        return Err(field(path, "robots", &robots(), &format!("{r:?} is not a robot name (blank or padded)")));
    }
    if let Some((i, r)) = header.robots.iter().enumerate().find(|(i, r)| header.robots[..*i].contains(r)) {
        return Err(field(path, "robots", &robots(), &format!("{r:?} is named twice (entry {i})")));
    }
    Ok(header)
}

/// Lays an override's value over the file's: a table key by key (so `[overrides.<robot>.layout]`
/// may give `spacing` alone), anything else replaced. A key the file's table does not have is
/// refused, as (its dotted key, its value).
fn override_value(slot: &mut toml::Value, over: &toml::Value, key: &str) -> Result<(), (String, String)> {
    match (slot, over) {
        (toml::Value::Table(base), toml::Value::Table(over)) => {
            for (k, v) in over {
                let inner = format!("{key}.{k}");
                let Some(slot) = base.get_mut(k) else { return Err((inner, v.to_string())) };
                override_value(slot, v, &inner)?;
            }
            Ok(())
        }
        (slot, over) => {
            *slot = over.clone();
            Ok(())
        }
    }
}

fn field(path: &Path, key: &str, value: &str, why: &str) -> TaskError {
    TaskError::Field { path: path.to_path_buf(), key: key.to_string(), value: value.to_string(), why: why.to_string() }
}

fn finite(path: &Path, key: &str, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v.abs() <= MAX_MAGNITUDE {
        Ok(())
    } else {
        Err(field(path, key, &v.to_string(), &format!("must be a finite number within ±{MAX_MAGNITUDE}")))
    }
}

fn positive(path: &Path, key: &str, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v > 0.0 && v <= MAX_MAGNITUDE {
        Ok(())
    } else {
        Err(field(path, key, &v.to_string(), &format!("must be a number > 0 and at most {MAX_MAGNITUDE}")))
    }
}

fn range(path: &Path, key: &str, r: Range, positive_sizes: bool) -> Result<(), TaskError> {
    let shown = format!("[{}, {}]", r[0], r[1]);
    if !r.iter().all(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE) {
        return Err(field(path, key, &shown, &format!("must be finite numbers within ±{MAX_MAGNITUDE}")));
    }
    if r[0] > r[1] {
        return Err(field(path, key, &shown, "is an empty range (lower > upper)"));
    }
    if positive_sizes && r[0] < MIN_SIZE {
        return Err(field(path, key, &shown, &format!("sizes must be at least {MIN_SIZE} m")));
    }
    Ok(())
}

/// Refuses a course of more than `MAX_OBSTACLES` obstacles (at most `count`, from the extent over
/// the smallest spacing), naming `key`.
fn obstacle_count(path: &Path, key: &str, value: f64, count: f64) -> Result<(), TaskError> {
    if count > MAX_OBSTACLES as f64 {
        let why = format!(
            "asks for up to {count:.0} obstacles at the smallest spacing; a course holds at most {MAX_OBSTACLES}"
        );
        return Err(field(path, key, &value.to_string(), &why));
    }
    Ok(())
}

/// The `[layout]` table's checks, its keys named as `layout.<key>`.
fn spacing(path: &Path, s: &Spacing) -> Result<(), TaskError> {
    finite(path, "layout.first_base", s.first_base)?;
    range(path, "layout.spacing", s.spacing, true)?;
    if !(s.course_end.is_finite() && s.course_end > s.first_base && s.course_end <= MAX_MAGNITUDE) {
        let why = format!("must be beyond layout.first_base and at most {MAX_MAGNITUDE}");
        return Err(field(path, "layout.course_end", &s.course_end.to_string(), &why));
    }
    obstacle_count(path, "layout.course_end", s.course_end, (s.course_end - s.first_base) / s.spacing[0])
}

/// Robots per task, for listings.
pub fn builtin_task_robots() -> BTreeMap<&'static str, Vec<String>> {
    BUILTIN_TASKS.iter().map(|t| (*t, TaskSpec::robots_of(t).unwrap_or_default())).collect()
}
