//! [`record_rollout`]: one episode of any `env::Policy` on a robot environment, rendered to an
//! animated GIF (side view, camera on the torso), a PNG of the last frame and, optionally, every frame
//! as a PNG. `render` (scripted policies) and `eval --render` (trained ones) both record through it.

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::gif::{GifOptions, GifWriter, WriteError, write_png};
use super::render::{Camera, Overlay, RenderError, RgbaImage, render_frame};
use super::world_view::world_scene;
use crate::env::{EnvError, Policy};
use crate::task::RobotEnv;

#[derive(Debug, Error)]
pub enum RolloutError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// What to record and where.
#[derive(Clone, Debug)]
pub struct RecordOptions<'a> {
    /// Control steps at most (the episode may end first).
    pub steps: usize,
    /// The episode's reset seed.
    pub seed: u64,
    /// The GIF; the last frame's PNG goes beside it (same name, `.png`).
    pub out: &'a Path,
    /// Also every frame as `frame_00000.png`, … in this folder.
    pub frames: Option<&'a Path>,
    /// Text before the step counter in each frame's overlay (e.g. "walker hurdles").
    pub label: String,
}

/// What was written, and how the episode went.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub gif: PathBuf,
    pub png: PathBuf,
    /// Control steps taken.
    pub steps: usize,
    /// The task score at the end.
    pub score: u32,
}

/// Resets `env` with `options.seed` and runs `policy` (given s followed by s^e) for up to
/// `options.steps` control steps, a frame before the first step and after each.
pub fn record_rollout(
    env: &mut dyn RobotEnv,
    policy: &mut dyn Policy,
    options: &RecordOptions<'_>,
) -> Result<Recording, RolloutError> {
    let reset = env.reset(options.seed)?;
    policy.reset();
    let mut obs = [reset.obs, reset.task_features].concat();
    let model = env.sim().model();
    let camera_height = model.root.origin().translation.z * 0.7;
    let gif_options = GifOptions { frame_delay_s: model.data.physics.control_interval.max(0.02), ..Default::default() };
    let frame = |env: &dyn RobotEnv, step: usize, score: u32, speed: f64| {
        let world = env.sim().world();
        let torso = world.torso_pose().translation.vector;
        let camera = Camera { center_z: camera_height.max(torso.z - 0.2), ..Camera::following(torso.x) };
        let overlay = Overlay::text(format!("{}  step {step}  score {score}  v {speed:.2} m/s", options.label));
        render_frame(&world_scene(world), &camera, &overlay)
    };
    let save_frame = |t: usize, image: &RgbaImage| -> Result<(), WriteError> {
        if let Some(dir) = options.frames {
            write_png(dir.join(format!("frame_{t:05}.png")), image)?;
        }
        Ok(())
    };
    let mut last = frame(env, 0, 0, 0.0)?;
    let mut gif = GifWriter::create(options.out, last.width, last.height, &gif_options)?;
    gif.add_frame(&last)?;
    save_frame(0, &last)?;
    let mut action = vec![0.0f32; env.action_dim()];
    let (mut steps, mut score) = (0, 0);
    for t in 1..=options.steps {
        policy.act(&obs, &mut action)?;
        let step = env.step(&action)?;
        (steps, score) = (t, step.info.score);
        last = frame(env, t, step.info.score, step.info.forward_velocity())?;
        gif.add_frame(&last)?;
        save_frame(t, &last)?;
        if step.terminated || step.truncated {
            break;
        }
        obs = [step.obs, step.task_features].concat();
    }
    let gif = gif.finish()?;
    let png = write_png(options.out.with_extension("png"), &last)?;
    Ok(Recording { gif, png, steps, score })
}
