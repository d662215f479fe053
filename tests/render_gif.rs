//! Rendered frames written as GIF and PNG decode back to what was written.

use std::fs::File;
use std::path::PathBuf;

use cmsprl::report::gif::{GifOptions, GifWriter, WriteError, write_gif, write_png};
use cmsprl::report::{Camera, Layer, Overlay, Primitive, RgbaImage, Scene, SceneShape, render_frame};
use nalgebra::Isometry3;

/// A fresh directory under the system temp dir, unique to this test process and name.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A small frame with a red ball at world x = `x`.
fn frame(x: f64) -> RgbaImage {
    let mut scene = Scene::new();
    scene.push(SceneShape::floor(0.0, Layer::Floor.default_color()));
    scene.push(SceneShape::new(
        Primitive::Ball { radius: 0.2 },
        Isometry3::translation(x, 0.0, 0.6),
        [220, 30, 30, 255],
        Layer::Robot,
    ));
    let cam = Camera { width: 160, height: 90, pixels_per_metre: 50.0, ..Camera::default() };
    render_frame(&scene, &cam, &Overlay::text(format!("x {x:.1}"))).unwrap()
}

#[test]
fn a_gif_decodes_back_with_its_frame_count_size_and_delay() {
    let dir = temp_dir("gif");
    // Nested: the writer makes missing parent directories.
    let path = dir.join("nested/rollout.gif");
    let frames: Vec<RgbaImage> = (0..5).map(|i| frame(-0.5 + 0.25 * i as f64)).collect();
    let options = GifOptions { frame_delay_s: 0.06, ..GifOptions::default() };
    write_gif(&path, &frames, &options).unwrap();

    let mut decode = gif::DecodeOptions::new();
    decode.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = decode.read_info(File::open(&path).unwrap()).unwrap();
    assert_eq!((decoder.width(), decoder.height()), (160, 90));
    let mut count = 0;
    while let Some(f) = decoder.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height, f.delay), (160, 90, 6));
        // Quantising keeps the ball red at its centre pixel.
        let (cx, cy) = (80 + ((-0.5 + 0.25 * count as f64) * 50.0) as i64, 45);
        let i = ((cy * 160 + cx) * 4) as usize;
        let centre = &f.buffer[i..i + 3];
        assert!(centre[0] > 180 && centre[1] < 80 && centre[2] < 80, "frame {count}: {centre:?}");
        count += 1;
    }
    assert_eq!(count, 5);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_streaming_writer_counts_frames_and_rejects_a_wrong_size() {
    let dir = temp_dir("stream");
    let path = dir.join("s.gif");
    let mut writer = GifWriter::create(&path, 160, 90, &GifOptions::default()).unwrap();
    writer.add_frame(&frame(0.0)).unwrap();
    let wrong = RgbaImage { width: 10, height: 10, pixels: vec![0; 400] };
    let err = writer.add_frame(&wrong).unwrap_err();
    assert!(matches!(err, WriteError::FrameSize { index: 1, .. }), "{err}");
    assert!(err.to_string().contains("s.gif"), "error names the file: {err}");
    assert_eq!(writer.frame_count(), 1);
    assert_eq!(writer.finish().unwrap(), path);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_gif_input_is_an_error_naming_the_file() {
    let dir = temp_dir("bad");
    let path = dir.join("bad.gif");
    let err = write_gif(&path, &[], &GifOptions::default()).unwrap_err();
    assert!(matches!(err, WriteError::NoFrames { .. }));
    for options in [
        GifOptions { frame_delay_s: 0.0, ..GifOptions::default() },
        GifOptions { frame_delay_s: f64::NAN, ..GifOptions::default() },
        GifOptions { quantizer_speed: 0, ..GifOptions::default() },
    ] {
        let err = GifWriter::create(&path, 10, 10, &options).err().expect("rejected");
        assert!(matches!(err, WriteError::BadOptions { .. }) && err.to_string().contains("bad.gif"), "{err}");
    }
    assert!(matches!(GifWriter::create(&path, 70_000, 10, &GifOptions::default()), Err(WriteError::GifSize { .. })));
    let short = RgbaImage { width: 160, height: 90, pixels: vec![0; 10] };
    assert!(matches!(write_gif(&path, &[short], &GifOptions::default()), Err(WriteError::PixelCount { .. })));
    // A directory where the file should go: an I/O error that names the path.
    std::fs::create_dir_all(dir.join("taken.gif")).unwrap();
    let err = write_gif(dir.join("taken.gif"), &[frame(0.0)], &GifOptions::default()).unwrap_err();
    assert!(matches!(err, WriteError::Io { .. }) && err.to_string().contains("taken.gif"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_png_decodes_back_to_the_same_pixels() {
    let dir = temp_dir("png");
    let path = dir.join("frame.png");
    let image = frame(0.3);
    write_png(&path, &image).unwrap();

    let decoder = png::Decoder::new(std::io::BufReader::new(File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height, info.color_type), (160, 90, png::ColorType::Rgba));
    assert_eq!(&buf[..info.buffer_size()], &image.pixels[..], "PNG is lossless");
    std::fs::remove_dir_all(&dir).unwrap();
}
