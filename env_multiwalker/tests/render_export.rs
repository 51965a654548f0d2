//! PNG and GIF output of rendered frames: they decode to the frames, and a
//! file that cannot be created is an error naming it.

use std::io::Cursor;
use std::path::PathBuf;

use env_multiwalker::Game;
use env_multiwalker::config::Config;
use env_multiwalker::consts::OBS_DIM;
use env_multiwalker::render::{Frame, GifRecorder, HEIGHT, Lidar, WIDTH, frame_of};

/// Frames of seed 0 after 0, 5, 10, ... steps of the zero policy.
fn frames(count: usize) -> Vec<Frame> {
    let config = Config::default();
    let n = config.n_walkers;
    let mut game = Game::new(&config, 0);
    let (mut obs, mut rewards) = (vec![0.0; n * OBS_DIM], vec![0.0; n]);
    game.reset(&mut obs);
    (0..count)
        .map(|i| {
            if i > 0 {
                for _ in 0..5 {
                    game.step(&vec![0.0; n * 4], &mut obs, &mut rewards)
                        .expect("valid action");
                }
            }
            frame_of(&game, Lidar::All)
        })
        .collect()
}

/// A path in the system temp dir unique to this process and test.
fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("mw-render-test-{}-{name}", std::process::id()))
}

#[test]
fn a_png_decodes_to_the_frame_and_the_file_holds_the_same_bytes() {
    let frame = frames(2).pop().expect("a frame");
    let bytes = frame.encode_png().expect("encode");
    let mut reader = png::Decoder::new(Cursor::new(&bytes))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    assert_eq!((info.width as usize, info.height as usize), (WIDTH, HEIGHT));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &frame.rgb[..]);

    let path = temp_path("frame.png");
    frame.save_png(&path).expect("save");
    let on_disk = std::fs::read(&path).expect("read back");
    std::fs::remove_file(&path).ok();
    assert_eq!(on_disk, bytes);
}

#[test]
fn a_gif_decodes_to_every_frame_pushed_at_the_steps_delay() {
    let pushed = frames(3);
    let mut gif = GifRecorder::new(Vec::new(), WIDTH, HEIGHT, 5).expect("recorder");
    for f in &pushed {
        gif.push(f).expect("push");
    }
    assert_eq!(gif.len(), 3);
    let bytes = gif.finish().expect("finish");

    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(Cursor::new(&bytes)).expect("gif header");
    assert_eq!(
        (decoder.width() as usize, decoder.height() as usize),
        (WIDTH, HEIGHT)
    );
    assert_eq!(decoder.repeat(), gif::Repeat::Infinite);
    let mut decoded = 0;
    while let Some(frame) = decoder.read_next_frame().expect("gif frame") {
        // Five steps of 1/50 s: 10 hundredths.
        assert_eq!(frame.delay, 10);
        assert_eq!(
            (frame.width as usize, frame.height as usize),
            (WIDTH, HEIGHT)
        );
        let rgb: Vec<u8> = frame
            .buffer
            .chunks_exact(4)
            .flat_map(|px| [px[0], px[1], px[2]])
            .collect();
        assert!(rgb == pushed[decoded].rgb, "frame {decoded} differs");
        decoded += 1;
    }
    assert_eq!(decoded, 3);
}

#[test]
fn files_in_a_missing_folder_are_errors_naming_the_path() {
    let folder = temp_path("no-such-folder");
    let png_path = folder.join("frame.png");
    let err = Frame::new().save_png(&png_path).expect_err("no folder");
    assert!(
        err.to_string().contains(&*png_path.to_string_lossy()),
        "{err}"
    );

    let gif_path = folder.join("ep.gif");
    let err = GifRecorder::create(&gif_path, WIDTH, HEIGHT, 1)
        .err()
        .expect("no folder");
    assert!(
        err.to_string().contains(&*gif_path.to_string_lossy()),
        "{err}"
    );
    assert!(!folder.exists());
}

#[test]
fn a_frame_of_another_size_is_refused() {
    let mut gif = GifRecorder::new(Vec::new(), 10, 10, 1).expect("recorder");
    let err = gif.push(&Frame::new()).expect_err("wrong size");
    assert!(err.to_string().contains("10 x 10"), "{err}");
    assert!(gif.is_empty());
}
