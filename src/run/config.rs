//! Configuration files: any run's config struct can be written as TOML, and a file laid over a
//! preset sets any hyperparameter without a command-line flag for it.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::RunError;

/// `base` with the TOML file at `path` laid over it: tables merge key by key, any other value
/// replaces the base's. A key the config does not have, or a value of the wrong type, is an error
/// naming the file and the key.
pub fn overlay_toml<T: Serialize + DeserializeOwned>(base: &T, path: &Path) -> Result<T, RunError> {
    let bad = |why: String| RunError::Config { path: path.to_path_buf(), why };
    let text = std::fs::read_to_string(path).map_err(RunError::io(path))?;
    let mut file: toml::Table = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let mut merged = toml::Table::try_from(base).map_err(|e| bad(format!("the base config: {e}")))?;
    // A job's config (one with the run-settings block) also takes its settings at the file's top
    // level, as files gave them before the block existed.
    if merged.get(super::settings::BLOCK).is_some_and(toml::Value::is_table) {
        super::settings::lift_flat_settings(&mut file).map_err(bad)?;
    }
    merge(&mut merged, file);
    toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| bad(e.to_string()))
}

/// A config struct that checks its own values (each config's `validate`, its error as text).
pub trait Validate {
    fn check(&self) -> Result<(), String>;
}

/// [`overlay_toml`], then the result checked: a value out of range is an error naming the file as
/// well as the field. (A file is checked as laid over the preset; command-line flags come after.)
pub fn config_file<T: Serialize + DeserializeOwned + Validate>(base: &T, path: &Path) -> Result<T, RunError> {
    let config = overlay_toml(base, path)?;
    config.check().map_err(|why| RunError::Config { path: path.to_path_buf(), why })?;
    Ok(config)
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            // An enum with data is a one-key table: naming another variant replaces it.
            (Some(toml::Value::Table(b)), toml::Value::Table(o))
                if b.len() == 1 && o.len() == 1 && b.keys().next() != o.keys().next() =>
            {
                base.insert(key, toml::Value::Table(o));
            }
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        lr: f64,
        width: usize,
    }

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Config {
        episodes: u64,
        net: Inner,
    }

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(rename_all = "snake_case")]
    enum Schedule {
        EverySteps { every: u64 },
        PerEpisode { updates: u64 },
    }

    #[test]
    fn a_file_can_name_another_variant_of_an_enum() {
        let dir = std::env::temp_dir().join(format!("cmsprl-config-enum-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        #[derive(Serialize, Deserialize, Debug, PartialEq)]
        struct C {
            schedule: Schedule,
        }
        std::fs::write(&path, "[schedule.per_episode]\nupdates = 50\n").unwrap();
        let c = overlay_toml(&C { schedule: Schedule::EverySteps { every: 1 } }, &path).unwrap();
        assert_eq!(c.schedule, Schedule::PerEpisode { updates: 50 });
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_overrides_what_it_names_and_refuses_what_the_config_lacks() {
        let dir = std::env::temp_dir().join(format!("cmsprl-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        let base = Config { episodes: 10, net: Inner { lr: 0.1, width: 8 } };
        std::fs::write(&path, "episodes = 20\n[net]\nlr = 0.5\n").unwrap();
        let c = overlay_toml(&base, &path).unwrap();
        assert_eq!(c, Config { episodes: 20, net: Inner { lr: 0.5, width: 8 } });
        std::fs::write(&path, "[net]\nwidht = 3\n").unwrap();
        let err = overlay_toml(&base, &path).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("widht"), "{err}");
        std::fs::write(&path, "episodes = \"many\"\n").unwrap();
        let err = overlay_toml(&base, &path).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("episodes"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
