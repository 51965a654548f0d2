//! Comparison with frames dumped from the real reference (PettingZoo's
//! `pistonball_v6` and the paper's SuperSuit chain; see
//! `src/render/reference_check/README.md`).
//!
//! The data is generated, not committed: the test makes (or reuses) the
//! project's pinned Python venv with `scripts/python-venv.sh` (needs
//! `python3` with `venv` and the package registry the first time), runs the
//! project's dump scripts with `SDL_VIDEODRIVER=dummy` into
//! `target/pistonball-reference/`, and compares. A dump is redone when its
//! script or arguments change. The test fails (never skips) when Python or
//! the packages cannot be had.
//!
//! `PISTONBALL_REFERENCE_FRAMES` / `PISTONBALL_REFERENCE_STACKS` point the
//! tests at a directory made by hand instead (for larger checks).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use env_pistonball::render::{Frame, FrameView, GrayStack64, STACK_BYTES};

/// The repository root (this crate's parent).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("env_pistonball lies in the workspace")
        .to_path_buf()
}

/// target/, the folder above release/deps/ where this test runs.
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    exe.ancestors()
        .nth(3)
        .expect("the test runs from target/<profile>/deps")
        .to_path_buf()
}

/// The venv's python, made once per test binary (tests share it).
fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let script = root().join("scripts/python-venv.sh");
        let out = Command::new(&script)
            .env("CLIPLAB_VENV", target_dir().join("py-venv"))
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
        assert!(
            out.status.success(),
            "{} failed (it needs python3 with venv, and the package registry on first use):\n{}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let path = String::from_utf8(out.stdout).expect("a UTF-8 path");
        PathBuf::from(path.trim())
    })
}

/// Runs `script` (in src/render/reference_check/) with `args` into a folder
/// under target/pistonball-reference/, unless a finished dump of the same
/// script text and arguments is there already. Returns the folder.
fn dump(script: &str, args: &[&str]) -> PathBuf {
    // One dump at a time: two tests may ask for data in parallel.
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let source = root()
        .join("env_pistonball/src/render/reference_check")
        .join(script);
    let text = std::fs::read_to_string(&source)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", source.display()));
    let name = format!("{}-{}", script.trim_end_matches(".py"), args.join("-"));
    let dir = target_dir().join("pistonball-reference").join(name);
    let stamp = dir.join(".done");
    let want = format!("{}\n{text}", args.join(" "));
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(want.as_str()) {
        return dir;
    }
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    let out = Command::new(python())
        .arg(&source)
        .arg(&dir)
        .args(args)
        .env("SDL_VIDEODRIVER", "dummy")
        .env("SDL_AUDIODRIVER", "dummy")
        .env("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python().display()));
    assert!(
        out.status.success(),
        "{script} {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&stamp, want).unwrap();
    dir
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Replays one dump of dump_frames.py; returns the frames compared.
fn compare_frames(dir: &Path) -> usize {
    let meta = String::from_utf8(read(dir.join("meta.txt"))).expect("meta.txt is text");
    let mut frame: Option<Frame> = None;
    let mut frames = 0;
    for line in meta.lines() {
        let v: Vec<f64> = line
            .split(' ')
            .map(|s| s.parse().expect("number in meta.txt"))
            .collect();
        let t = v[0] as usize;
        let ys: Vec<f32> = v[4..].iter().map(|&y| y as f32).collect();
        let n = ys.len();
        let frame = frame.get_or_insert_with(|| Frame::new(n));
        let view = FrameView {
            n_pistons: n,
            ball_x: v[1] as f32,
            ball_y: v[2] as f32,
            ball_angle: v[3] as f32,
            piston_y: &ys,
        };
        if t == 0 {
            frame.draw_reset(&view);
        } else {
            frame.draw(&view);
        }
        let reference = read(dir.join(format!("frame_{t:04}.bin")));
        assert_eq!(reference.len(), frame.rgb.len(), "frame {t} size");
        let in_sprite_box = |x: usize, y: usize| {
            if !(40..40 + 40 * n).contains(&x) {
                return false;
            }
            let head_top = (v[4 + (x - 40) / 40] - 5.0) as usize;
            (497..520).contains(&y) || (head_top..head_top + 11).contains(&y)
        };
        for y in 0..frame.height {
            for x in 0..frame.width {
                let at = (y * frame.width + x) * 3;
                if frame.rgb[at..at + 3] != reference[at..at + 3] && !in_sprite_box(x, y) {
                    panic!(
                        "{}: frame {t} pixel ({x}, {y}): ours {:?}, reference {:?}",
                        dir.display(),
                        &frame.rgb[at..at + 3],
                        &reference[at..at + 3]
                    );
                }
            }
        }
        frames += 1;
    }
    frames
}

/// Every pixel outside the piston sprite boxes equals the reference's,
/// frame after frame. The dumps: N_PISTONS STEPS SEED MODE (d discrete
/// random, c continuous random, h heuristic); about 200 frames (the n = 3 episode ends at
/// step 73), with the ball rolling far enough to make the background repaint.
#[test]
fn frames_match_the_reference_outside_the_sprites() {
    let dirs: Vec<PathBuf> = match std::env::var_os("PISTONBALL_REFERENCE_FRAMES") {
        Some(dir) => vec![PathBuf::from(dir)],
        None => [
            ["20", "40", "3", "d"],
            ["15", "40", "1", "c"],
            ["15", "40", "0", "h"],
            ["3", "120", "2", "d"],
        ]
        .iter()
        .map(|args| dump("dump_frames.py", args))
        .collect(),
    };
    let mut frames = 0;
    for dir in &dirs {
        let n = compare_frames(dir);
        assert!(n > 1, "{} lists {n} frames", dir.display());
        frames += n;
    }
    eprintln!("{frames} reference frames match outside the sprite boxes");
}

/// The 4 x 64 x 64 stacks equal SuperSuit's bytes when fed the reference's
/// own frames (with SuperSuit's zero-filled start).
#[test]
fn stacks_match_supersuit_on_reference_frames() {
    let dir = match std::env::var_os("PISTONBALL_REFERENCE_STACKS") {
        Some(dir) => PathBuf::from(dir),
        None => dump("dump_supersuit.py", &["20", "30", "3"]),
    };
    let header = String::from_utf8(read(dir.join("steps.txt"))).expect("steps.txt is text");
    let mut fields = header
        .split_whitespace()
        .map(|s| s.parse::<usize>().expect("number"));
    let (n, steps) = (fields.next().expect("n"), fields.next().expect("steps"));
    assert!(steps > 0, "{} holds no step", dir.display());
    let mut frame = Frame::new(n);
    let mut stack = GrayStack64::new(n);
    let mut out = vec![0u8; STACK_BYTES];
    for t in 0..=steps {
        frame
            .rgb
            .copy_from_slice(&read(dir.join(format!("frame_{t:04}.bin"))));
        frame.mark_all_changed();
        if t == 0 {
            stack.reset_zeroed(&frame);
        } else {
            stack.push(&frame);
        }
        let expected = read(dir.join(format!("stack_{t:04}.bin")));
        for piston in 0..n {
            stack.write(piston, &mut out);
            let reference = &expected[piston * STACK_BYTES..(piston + 1) * STACK_BYTES];
            assert!(
                out == reference,
                "step {t} piston {piston}: stack differs from SuperSuit"
            );
        }
    }
}
