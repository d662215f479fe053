//! Physics blow-ups as events: every job counts its episodes' blow-ups (a `physics_blowups` column of
//! `metrics.csv`), and a run whose episodes blow up more often than [`BlowupLimit`] allows stops
//! with an error naming the robot and the joint that diverged, instead of training on garbage.
//!
//! The window is this process's episodes: a resumed run starts it empty (the learning state resumes
//! bit for bit; this guard only watches it).

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::RunError;

/// When a run stops for physics blow-ups: more than `max_fraction` of its last `window` episodes
/// blew up (at reset or in a step). The defaults stop a robot that blows up in every episode after
/// 11 episodes and let a rare blow-up pass; `max_fraction = 1` never stops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlowupLimit {
    /// Episodes the rule looks back over.
    pub window: u64,
    /// The largest share of those episodes that may blow up, in [0, 1].
    pub max_fraction: f64,
}

impl Default for BlowupLimit {
    fn default() -> Self {
        Self { window: 20, max_fraction: 0.5 }
    }
}

/// Largest [`BlowupLimit::window`].
pub const MAX_BLOWUP_WINDOW: u64 = 1_000_000;

impl BlowupLimit {
    /// The first field out of range: (field under `blowups.`, value, why).
    pub fn check(&self) -> Option<(&'static str, String, &'static str)> {
        if self.window == 0 || self.window > MAX_BLOWUP_WINDOW {
            return Some(("blowups.window", self.window.to_string(), "must be in 1..=1000000 episodes"));
        }
        if !(0.0..=1.0).contains(&self.max_fraction) {
            return Some(("blowups.max_fraction", self.max_fraction.to_string(), "must be in [0, 1] (1: never stop)"));
        }
        None
    }
}

/// The last `window` episodes' blow-ups, checked against the limit after each episode.
#[derive(Clone, Debug)]
pub struct BlowupGuard {
    limit: BlowupLimit,
    recent: VecDeque<bool>,
}

impl BlowupGuard {
    pub fn new(limit: &BlowupLimit) -> Self {
        Self { limit: limit.clone(), recent: VecDeque::new() }
    }

    /// Records an episode with `blowups` physics blow-ups, `diverged` saying what diverged in the
    /// last of them; an error once more than the limit's share of the last `window` episodes blew up.
    pub fn record(&mut self, blowups: u64, diverged: Option<&str>) -> Result<(), RunError> {
        let window = usize::try_from(self.limit.window).unwrap_or(usize::MAX);
        if self.recent.len() == window {
            self.recent.pop_front();
        }
        self.recent.push_back(blowups > 0);
        let blown = self.recent.iter().filter(|&&b| b).count() as u64;
        if blowups > 0 && blown as f64 > self.limit.max_fraction * self.limit.window as f64 {
            return Err(RunError::Blowups {
                blown,
                window: self.limit.window,
                max_fraction: self.limit.max_fraction,
                diverged: diverged.unwrap_or("(not recorded)").to_string(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_stops_once_more_than_the_share_of_its_window_blew_up() {
        let mut guard = BlowupGuard::new(&BlowupLimit { window: 4, max_fraction: 0.5 });
        // Two of four may blow up; a third within the window stops the run, naming what diverged.
        for blowups in [1, 0, 0, 1, 0, 0, 1, 0] {
            guard.record(blowups, Some("robot `r`: joint `j`")).unwrap();
        }
        guard.record(1, Some("robot `r`: joint `j`")).unwrap();
        let err = guard.record(2, Some("robot `r`: joint `j`")).unwrap_err().to_string();
        assert!(err.contains("3 of the last 4 episodes") && err.contains("robot `r`: joint `j`"), "{err}");
        // 1 never stops; out-of-range limits name the field.
        let mut never = BlowupGuard::new(&BlowupLimit { window: 2, max_fraction: 1.0 });
        (0..5).for_each(|_| never.record(1, None).unwrap());
        assert_eq!(BlowupLimit { window: 0, ..BlowupLimit::default() }.check().unwrap().0, "blowups.window");
        let nan = BlowupLimit { max_fraction: f64::NAN, ..BlowupLimit::default() };
        assert_eq!(nan.check().unwrap().0, "blowups.max_fraction");
        assert!(BlowupLimit::default().check().is_none());
    }
}
