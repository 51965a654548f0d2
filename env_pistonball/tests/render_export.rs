//! PNG and GIF output.

use std::path::PathBuf;

use env_pistonball::render::palette::ALL_COLORS;
use env_pistonball::render::{Frame, FrameView, GifRecorder};

fn drawn_frame(n: usize, step: usize, frame: &mut Frame) {
    let ys: Vec<f32> = (0..n)
        .map(|i| 491.0 - 4.0 * ((i + step) % 17) as f32)
        .collect();
    let v = FrameView {
        n_pistons: n,
        ball_x: 100.0 + 25.0 * step as f32,
        ball_y: 380.0,
        ball_angle: 0.3 * step as f32,
        piston_y: &ys,
    };
    if step == 0 {
        frame.draw_reset(&v)
    } else {
        frame.draw(&v)
    }
}

/// A path in the system temp dir unique to this process and test.
fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("render-test-{}-{name}", std::process::id()))
}

#[test]
fn png_decodes_to_the_frame() {
    let mut f = Frame::new(5);
    drawn_frame(5, 0, &mut f);
    drawn_frame(5, 3, &mut f);
    let bytes = f.encode_png().expect("encode");
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    assert_eq!(
        (info.width as usize, info.height as usize),
        (f.width, f.height)
    );
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &f.rgb[..]);

    let path = temp_path("frame.png");
    f.save_png(&path).expect("save");
    let on_disk = std::fs::read(&path).expect("read back");
    std::fs::remove_file(&path).ok();
    assert_eq!(on_disk, bytes);
}

#[test]
fn png_save_to_a_missing_directory_names_the_path() {
    let f = Frame::new(2);
    let path = temp_path("no-such-dir").join("x.png");
    let err = f.save_png(&path).expect_err("must fail");
    assert!(err.to_string().contains("no-such-dir"), "{err}");
}

#[test]
fn gif_holds_every_frame_and_ends_on_the_last() {
    let n = 4;
    let mut f = Frame::new(n);
    let mut rec = GifRecorder::new(f.width, f.height).expect("recorder");
    let steps = 7;
    for step in 0..steps {
        // Step 4 repeats step 3's state: an unchanged frame still counts.
        drawn_frame(n, if step == 4 { 3 } else { step }, &mut f);
        rec.push(&f).expect("push");
    }
    assert_eq!(rec.len(), steps);
    let path = temp_path("episode.gif");
    rec.finish(&path).expect("finish");
    let bytes = std::fs::read(&path).expect("read back");
    std::fs::remove_file(&path).ok();

    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::Indexed);
    let mut decoder = options
        .read_info(std::io::Cursor::new(bytes))
        .expect("gif header");
    assert_eq!(
        (decoder.width() as usize, decoder.height() as usize),
        (f.width, f.height)
    );
    let palette: Vec<[u8; 3]> = decoder
        .global_palette()
        .expect("global palette")
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    assert!(ALL_COLORS.iter().all(|c| palette.contains(c)));
    // Composite the frames (each is drawn over the previous one).
    let mut canvas = vec![0u8; f.width * f.height];
    let mut count = 0;
    while let Some(frame) = decoder.read_next_frame().expect("gif frame") {
        assert_eq!(frame.delay, 5, "20 fps");
        for row in 0..frame.height as usize {
            let y = frame.top as usize + row;
            let src = &frame.buffer[row * frame.width as usize..(row + 1) * frame.width as usize];
            let at = y * f.width + frame.left as usize;
            canvas[at..at + src.len()].copy_from_slice(src);
        }
        count += 1;
    }
    assert_eq!(count, steps);
    let rgb: Vec<u8> = canvas.iter().flat_map(|&i| palette[i as usize]).collect();
    assert!(rgb == f.rgb, "the composited GIF equals the last frame");
}

#[test]
fn gif_rejects_a_frame_of_another_size() {
    let mut rec = GifRecorder::new(160, 560).expect("recorder");
    let err = rec.push(&Frame::new(5)).expect_err("size mismatch");
    assert!(err.to_string().contains("160 x 560"), "{err}");
}
