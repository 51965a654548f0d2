//! Replay of reference episodes and the start-state setter.
//!
//! The data files are PettingZoo's own episodes (see `tests/data/README.md`).

use env_pistonball::config::Config;
use env_pistonball::game::{Game, StartState, StartStateError};
use env_pistonball::policy::{Policy, PolicyKind};
use env_pistonball::replay::{TraceFile, error_table, replay_file};

fn load(name: &str) -> TraceFile {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("committed test data");
    TraceFile::parse(&text).expect("valid trace file")
}

/// Eight heuristic episodes of the reference at n = 20 with random rotation, replayed
/// open loop. With Chipmunk's contact model (`env_pistonball::ball_space`) the ball
/// follows the reference to within rounding for the first cycles (median |x error|
/// 0.000 px after 1, 3 and 5 cycles, p90 0.62 / 0.41 / 0.03 px); the rapier port
/// before it was off by a median of 0.086 / 0.064 / 1.80 px (p90 7.9 / 17.6 / 35.6).
#[test]
fn heuristic_episodes_follow_the_reference() {
    let file = load("heuristic_n20_seeds100-107.json");
    let replayed = replay_file(&file).unwrap();
    let x = error_table(&file, &replayed, 0, &[1, 3, 5]);
    eprintln!("{x:?}");
    assert_eq!(x[0].episodes, 8);
    for row in &x {
        assert!(
            row.median <= 0.01,
            "median |x error| after {} cycles: {x:?}",
            row.cycle
        );
        assert!(
            row.p90 <= 1.0,
            "p90 |x error| after {} cycles: {x:?}",
            row.cycle
        );
    }
}

/// The clean probe replayed through its first two cycles: every one of the 13 spins
/// (landing, sliding, rolling, catching in a notch) gives the reference's ball state
/// to 0.01 px and 0.1 rad/s. The rapier port was 10.5 px off in x after one cycle
/// for every spin of 9.4 rad/s or more (it landed beside the notch at x = 760 and
/// shared the impact with the neighbour's rounded end differently). Solving the
/// contacts in shape order (walls, then pistons left to right) instead of the
/// reverse moves even the ball without spin 17.9 px off its flat top in the first
/// cycle: the rounded end, solved first, takes the landing.
#[test]
fn the_spin_probe_follows_the_reference_state_by_state() {
    let file = load("spin_drop_n20.json");
    let replayed = replay_file(&file).unwrap();
    for (ours, reference) in replayed.iter().zip(&file.episodes) {
        for cycle in 0..2 {
            let (a, b) = (ours.ball[cycle], reference.ball[cycle]);
            let err = |f: usize| (f64::from(a[f]) - b[f]).abs();
            assert!(
                err(0) < 0.01 && err(1) < 0.01,
                "w {}: position after {} cycles {a:?} vs the reference's {b:?}",
                reference.init.ball_angvel,
                cycle + 1
            );
            assert!(
                err(5) < 0.1,
                "w {}: angular velocity after {} cycles {a:?} vs {b:?}",
                reference.init.ball_angvel,
                cycle + 1
            );
        }
    }
}

/// The clean probe: the ball dropped with spin w onto 20 level, holding pistons.
/// In the reference a ball spinning at 9.4 rad/s or more slides through the whole
/// first cycle, so kinetic friction alone sets how far it gets: the same x for every
/// such spin. Before the fix the distance depended on the spin (726.9, 726.9, 716.0,
/// 711.2 for -18.85, -15.71, -12.57, -9.42 rad/s), and -15.71 and -18.85 rad/s gave
/// identical paths because rapier capped the spin at pi/4 rad per step.
#[test]
fn a_sliding_ball_moves_as_kinetic_friction_says_whatever_its_spin() {
    let file = load("spin_drop_n20.json");
    let replayed = replay_file(&file).unwrap();
    let spin = |e: usize| file.episodes[e].init.ball_angvel;
    // Episodes 0..4: -6 pi, -5 pi, -4 pi, -3 pi rad/s.
    let x1: Vec<f32> = (0..4).map(|e| replayed[e].ball[0][0]).collect();
    let spread =
        x1.iter().cloned().fold(f32::MIN, f32::max) - x1.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread < 0.5,
        "x after one cycle depends on the spin: {x1:?}"
    );
    for e in 0..4 {
        let reference = file.episodes[e].ball[0][0];
        let ours = f64::from(x1[e]);
        assert!(
            (ours - reference).abs() < 12.0,
            "w {}: x after one cycle {ours} vs the reference's {reference}",
            spin(e)
        );
        // Angular velocity after one cycle: friction takes the same 7.2 rad/s off.
        let (w_ref, w_ours) = (
            file.episodes[e].ball[0][5],
            f64::from(replayed[e].ball[0][5]),
        );
        assert!(
            (w_ours - w_ref).abs() < 1.0,
            "w {}: angular velocity after one cycle {w_ours} vs {w_ref}",
            spin(e)
        );
    }
    // No spin cap: -18.85 rad/s carries the ball further than -15.71 by the third cycle
    // (reference: 361.5 vs 402.0).
    let (fast, slower) = (replayed[0].ball[2][0], replayed[1].ball[2][0]);
    assert!(
        slower - fast > 20.0,
        "-6 pi and -5 pi rad/s should part: x after 3 cycles {fast} vs {slower}"
    );
    // A ball with no spin stays where it landed; one spinning right stops at the wall.
    assert_eq!(replayed[6].ball[9][0], 770.0);
    assert!((replayed[12].ball[9][0] - 799.1).abs() < 0.5);
}

/// A replayed episode from a state the game itself produced gives its own
/// trajectory back exactly, and `reset_to` leaves the game's own stream alone.
#[test]
fn reset_to_reproduces_a_games_own_episode_exactly() {
    let config = Config::paper();
    let mut game = Game::new(&config, 42);
    game.reset();
    let start = StartState::of(&game);
    let mut policy = Policy::new(PolicyKind::Heuristic, 0);
    let n = config.n_pistons;
    let (mut actions, mut rewards) = (vec![0.0f32; n], vec![0.0f32; n]);
    let mut recorded = Vec::new();
    loop {
        policy.act(&game, &mut actions);
        let out = game.step(&actions, &mut rewards);
        recorded.push((actions.clone(), game.ball_state(), rewards.clone(), out));
        if out.terminated || out.truncated {
            break;
        }
    }
    assert!(recorded.len() > 5);
    let mut fresh = Game::new(&config, 7);
    fresh.reset_to(&start).unwrap();
    assert_eq!(StartState::of(&fresh), start);
    for (t, (a, ball, r, out)) in recorded.iter().enumerate() {
        let got = fresh.step(a, &mut rewards);
        assert_eq!(&fresh.ball_state(), ball, "cycle {t}");
        assert_eq!(&rewards, r, "cycle {t}");
        assert_eq!(&got, out, "cycle {t}");
    }
    // The stream: after reset_to, reset() draws what it would have drawn without it.
    let mut a = Game::new(&config, 3);
    let mut b = Game::new(&config, 3);
    b.reset_to(&start).unwrap();
    a.reset();
    b.reset();
    assert_eq!(StartState::of(&a), StartState::of(&b));
}

#[test]
fn reset_to_rejects_states_that_do_not_fit() {
    let config = Config::paper();
    let mut game = Game::new(&config, 0);
    let good = StartState::of(&game);
    let mut s = good.clone();
    s.piston_y.pop();
    assert_eq!(
        game.reset_to(&s),
        Err(StartStateError::PistonCount { got: 14, want: 15 })
    );
    let mut s = good.clone();
    s.piston_y[3] = 495.0;
    assert_eq!(
        game.reset_to(&s),
        Err(StartStateError::PistonOutOfRange {
            index: 3,
            value: 495.0
        })
    );
    let mut s = good.clone();
    s.ball_angvel = f32::NAN;
    assert!(matches!(
        game.reset_to(&s),
        Err(StartStateError::NotFinite {
            field: "ball_angvel",
            ..
        })
    ));
    let mut s = good;
    s.ball_x = 700.0;
    assert!(matches!(
        game.reset_to(&s),
        Err(StartStateError::BallOutside {
            field: "ball_x",
            ..
        })
    ));
}
