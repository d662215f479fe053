//! report owns what people look at: rendering of rollouts, plots, tables.
//!
//! It depends on no physics: a caller describes each frame as a [`render::Scene`] of plain primitives
//! (converting its colliders), and gets back an RGBA buffer, a GIF or PNG files.
//!
//! - [`render`]: the scene description and the side-view rasteriser ([`render::render_frame`]).
//! - [`gif`]: animated GIFs and PNG stills of rendered frames.
//! - [`world_view`]: a physics `World` as a `Scene` (the only part that knows the simulator).
//! - [`rollout`]: one episode of any policy recorded as a GIF (the one rendering loop).
//! - [`plot`]: line charts of a run's `metrics.csv` (learning curves) as PNG.
//! - [`band`]: mean lines with a shaded ± std band (curves over seeds).
//! - [`scatter`]: scatter plots coloured by a value, with a colour bar.
//! - [`violin`]: distributions side by side as violins.
//! - [`tsne`]: exact t-SNE, a 2-D embedding of high-dimensional points.
//!
//! The charts share their axes, ticks, labels and colour scale (`axes`).

mod axes;
pub mod band;
mod font;
pub mod gif;
pub mod plot;
mod raster;
pub mod render;
pub mod rollout;
pub mod scatter;
pub mod tsne;
pub mod violin;
pub mod world_view;

pub use axes::viridis;

pub use render::{Camera, Layer, Overlay, Primitive, RenderError, RgbaImage, Scene, SceneShape, render_frame};
pub use rollout::{RecordOptions, Recording, RolloutError, record_rollout};
pub use world_view::world_scene;
