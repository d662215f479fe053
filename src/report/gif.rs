//! Writing rendered frames to disk: animated GIFs (streamed, so a 1000-step rollout never holds all
//! its frames in memory) and PNG stills.
//!
//! GIF frames hold at most 256 colours, so each frame is quantised to its own palette (NeuQuant, via
//! the `gif` crate's `Frame::from_rgba_speed`). Our frames are mostly flat colours plus anti-aliased
//! edges, which a per-frame palette reproduces with no visible banding.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::render::RgbaImage;

/// How the GIF plays.
#[derive(Clone, Debug, PartialEq)]
pub struct GifOptions {
    /// Time each frame is shown, seconds (e.g. the control interval × the frame stride). GIF stores
    /// hundredths of a second, so it is rounded to that, and raised to at least 0.02 s because
    /// browsers show shorter delays (0 or 0.01 s) as 0.1 s.
    pub frame_delay_s: f64,
    /// Loop forever (true) or play once.
    pub repeat: bool,
    /// Colour quantiser speed, 1 (best, slowest) to 30 (fastest); 10 is a good balance.
    pub quantizer_speed: i32,
}

impl Default for GifOptions {
    fn default() -> Self {
        GifOptions { frame_delay_s: 0.04, repeat: true, quantizer_speed: 10 }
    }
}

/// A failure to write an image file; every variant names the file.
#[derive(Debug, Error)]
pub enum WriteError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: GIF encoding failed: {source}")]
    Gif { path: PathBuf, source: ::gif::EncodingError },
    #[error("{path}: PNG encoding failed: {source}")]
    Png { path: PathBuf, source: png::EncodingError },
    #[error("{path}: frame {index} is {got_width}x{got_height}, the file is {width}x{height}")]
    FrameSize { path: PathBuf, index: usize, width: u32, height: u32, got_width: u32, got_height: u32 },
    #[error("{path}: image {width}x{height} has {got} bytes of pixels, expected width x height x 4")]
    PixelCount { path: PathBuf, width: u32, height: u32, got: usize },
    #[error("{path}: size {width}x{height} is not a valid GIF size (1 to 65535 pixels a side)")]
    GifSize { path: PathBuf, width: u32, height: u32 },
    #[error("{path}: {problem}")]
    BadOptions { path: PathBuf, problem: String },
    #[error("{path}: no frames to write")]
    NoFrames { path: PathBuf },
}

/// An animated GIF being written one frame at a time. Call [`GifWriter::finish`] at the end: it writes
/// the trailer and reports the last I/O error (dropping the writer would finish silently).
pub struct GifWriter {
    path: PathBuf,
    encoder: ::gif::Encoder<BufWriter<File>>,
    width: u32,
    height: u32,
    delay_cs: u16,
    speed: i32,
    frames: usize,
}

impl GifWriter {
    /// Create (or overwrite) the GIF at `path`, making missing parent directories, for frames of
    /// `width` × `height` pixels.
    pub fn create(path: impl AsRef<Path>, width: u32, height: u32, options: &GifOptions) -> Result<Self, WriteError> {
        let path = path.as_ref().to_path_buf();
        let bad = |problem: String| WriteError::BadOptions { path: path.clone(), problem };
        if !(options.frame_delay_s.is_finite() && options.frame_delay_s > 0.0) {
            return Err(bad(format!("frame delay {} s must be finite and positive", options.frame_delay_s)));
        }
        if !(1..=30).contains(&options.quantizer_speed) {
            return Err(bad(format!("quantizer speed {} must be 1 to 30", options.quantizer_speed)));
        }
        let (Ok(w16), Ok(h16)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(WriteError::GifSize { path, width, height });
        };
        if w16 == 0 || h16 == 0 {
            return Err(WriteError::GifSize { path, width, height });
        }
        let delay_cs = (options.frame_delay_s * 100.0).round().clamp(2.0, u16::MAX as f64) as u16;

        let file = create_file(&path)?;
        let gif_err = |source| WriteError::Gif { path: path.clone(), source };
        // No global palette: each frame carries the palette its quantiser chose.
        let mut encoder = ::gif::Encoder::new(BufWriter::new(file), w16, h16, &[]).map_err(gif_err)?;
        // Without a repeat extension a GIF plays once (a loop count of 0 would mean forever).
        if options.repeat {
            encoder.set_repeat(::gif::Repeat::Infinite).map_err(gif_err)?;
        }
        Ok(GifWriter { path, encoder, width, height, delay_cs, speed: options.quantizer_speed, frames: 0 })
    }

    /// Append one frame; it must have the size given to [`GifWriter::create`].
    pub fn add_frame(&mut self, image: &RgbaImage) -> Result<(), WriteError> {
        if (image.width, image.height) != (self.width, self.height) {
            return Err(WriteError::FrameSize {
                path: self.path.clone(),
                index: self.frames,
                width: self.width,
                height: self.height,
                got_width: image.width,
                got_height: image.height,
            });
        }
        check_pixel_count(&self.path, image)?;
        // The quantiser works in place, so it gets a copy (one frame, ~1 MB at 640 × 360).
        let mut pixels = image.pixels.clone();
        let mut frame = ::gif::Frame::from_rgba_speed(self.width as u16, self.height as u16, &mut pixels, self.speed);
        frame.delay = self.delay_cs;
        self.encoder.write_frame(&frame).map_err(|source| WriteError::Gif { path: self.path.clone(), source })?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Write the trailer and flush the file; returns its path.
    pub fn finish(self) -> Result<PathBuf, WriteError> {
        let GifWriter { path, encoder, .. } = self;
        let mut out = encoder.into_inner().map_err(|source| WriteError::Gif { path: path.clone(), source })?;
        out.flush().map_err(|source| WriteError::Io { path: path.clone(), source })?;
        Ok(path)
    }
}

/// Write `frames` (all one size, at least one) as an animated GIF at `path`.
pub fn write_gif(path: impl AsRef<Path>, frames: &[RgbaImage], options: &GifOptions) -> Result<PathBuf, WriteError> {
    let path = path.as_ref();
    let Some(first) = frames.first() else {
        return Err(WriteError::NoFrames { path: path.to_path_buf() });
    };
    let mut writer = GifWriter::create(path, first.width, first.height, options)?;
    for frame in frames {
        writer.add_frame(frame)?;
    }
    writer.finish()
}

/// Write one image as an RGBA PNG at `path`, making missing parent directories.
pub fn write_png(path: impl AsRef<Path>, image: &RgbaImage) -> Result<PathBuf, WriteError> {
    let path = path.as_ref().to_path_buf();
    check_pixel_count(&path, image)?;
    let file = create_file(&path)?;
    let png_err = |source| WriteError::Png { path: path.clone(), source };
    let mut encoder = png::Encoder::new(BufWriter::new(file), image.width, image.height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(png_err)?;
    writer.write_image_data(&image.pixels).map_err(png_err)?;
    writer.finish().map_err(png_err)?;
    Ok(path)
}

/// The encoders trust the buffer length; check it here so a malformed image is an error, not a panic.
fn check_pixel_count(path: &Path, image: &RgbaImage) -> Result<(), WriteError> {
    let expected = image.width as usize * image.height as usize * 4;
    if image.pixels.len() != expected || expected == 0 {
        return Err(WriteError::PixelCount {
            path: path.to_path_buf(),
            width: image.width,
            height: image.height,
            got: image.pixels.len(),
        });
    }
    Ok(())
}

fn create_file(path: &Path) -> Result<File, WriteError> {
    let io_err = |source| WriteError::Io { path: path.to_path_buf(), source };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(io_err)?;
    }
    File::create(path).map_err(io_err)
}
