//! `env-multiwalker render` and `record` as a user runs them: the files
//! decode, the frames are the library's for the same episode, the GIF holds
//! the episode `rollout` plays on the same seed, and bad input is refused
//! with the reason.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use env_multiwalker::Game;
use env_multiwalker::config::Config;
use env_multiwalker::consts::OBS_DIM;
use env_multiwalker::render::{HEIGHT, Lidar, WIDTH, frame_of};

const EXE: &str = env!("CARGO_BIN_EXE_env-multiwalker");

/// A fresh folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mw-render-cli-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE)
        .args(args)
        .output()
        .expect("run env-multiwalker")
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).expect("png file");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn render_writes_the_frame_the_library_draws_after_those_steps() {
    let dir = temp_dir("render");
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    for out in [&a, &b] {
        let args = [
            "render", "--seed", "5", "--steps", "12", "--policy", "zero", "--lidar", "all",
        ];
        let printed = ok(&[&args[..], &["--out", out.to_str().expect("utf-8")]].concat());
        assert!(printed.contains("600x400, step 12, seed 5"), "{printed}");
    }
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));

    // The same episode in the library: the game's second reset, then 12
    // zero steps.
    let config = Config::default();
    let n = config.n_walkers;
    let mut game = Game::new(&config, 5);
    let (mut obs, mut rewards) = (vec![0.0; n * OBS_DIM], vec![0.0; n]);
    game.reset(&mut obs);
    for _ in 0..12 {
        game.step(&vec![0.0; n * 4], &mut obs, &mut rewards)
            .expect("step");
    }
    let (w, h, rgb) = decode_png(&a);
    assert_eq!((w as usize, h as usize), (WIDTH, HEIGHT));
    assert!(
        rgb == frame_of(&game, Lidar::All).rgb,
        "the PNG is not the library's frame"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The `"length": {"mean": L` of rollout's JSON.
fn rollout_length(seed: &str) -> u32 {
    let json = ok(&[
        "rollout",
        "--policy",
        "random",
        "--episodes",
        "1",
        "--seed",
        seed,
        "--json",
    ]);
    let rest = json
        .split("\"length\": {\"mean\": ")
        .nth(1)
        .expect("length field");
    let mean: f64 = rest
        .split(',')
        .next()
        .and_then(|v| v.parse().ok())
        .expect("a number");
    mean as u32
}

#[test]
fn record_writes_the_episode_rollout_plays_one_frame_every_k_steps() {
    let dir = temp_dir("record");
    let out = dir.join("ep.gif");
    let printed = ok(&[
        "record",
        "--seed",
        "0",
        "--policy",
        "random",
        "--episodes",
        "1",
        "--every",
        "4",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    let length = rollout_length("0");
    assert!(
        printed.contains(&format!("episode lengths {length})")),
        "{printed} vs {length}"
    );

    let file = std::fs::File::open(&out).expect("gif file");
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::io::BufReader::new(file))
        .expect("gif header");
    assert_eq!(
        (decoder.width() as usize, decoder.height() as usize),
        (WIDTH, HEIGHT)
    );
    let mut frames = 0;
    while let Some(frame) = decoder.read_next_frame().expect("gif frame") {
        assert_eq!(frame.delay, 8, "4 steps of 2 hundredths");
        frames += 1;
    }
    // The reset frame, every 4th step, and the last step when it is not one.
    let expected = 1 + length / 4 + u32::from(!length.is_multiple_of(4));
    assert_eq!(frames, expected, "episode of {length} steps");
    assert!(
        printed.contains(&format!("({expected} frames")),
        "{printed}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_out_in_a_missing_folder_or_a_bad_count_is_refused_with_the_reason() {
    let missing = std::env::temp_dir().join(format!("mw-render-cli-{}-absent", std::process::id()));
    for (command, file) in [("render", "f.png"), ("record", "e.gif")] {
        let path = missing.join(file);
        let path = path.to_str().expect("utf-8");
        let out = run(&[command, "--policy", "zero", "--out", path]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{command} succeeded");
        assert!(stderr.contains(path), "{command}: {stderr}");
        assert!(
            stderr.contains("No such file or directory"),
            "{command}: {stderr}"
        );
    }
    assert!(!missing.exists());

    for (flag, value) in [("--every", "0"), ("--episodes", "0")] {
        let out = run(&["record", "--policy", "zero", "--out", "x.gif", flag, value]);
        assert!(!out.status.success(), "{flag} {value} accepted");
        assert!(String::from_utf8_lossy(&out.stderr).contains(flag));
    }
    let out = run(&["render", "--out", "x.png", "--set", "n_walkers=0"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("n_walkers"),
        "{stderr}"
    );
    assert!(!Path::new("x.png").exists() && !Path::new("x.gif").exists());
}
