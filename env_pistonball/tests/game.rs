//! The game against the reference spec: geometry, actions, reward, termination.

use env_pistonball::config::Config;
use env_pistonball::game::{
    DT, Game, PISTON_Y_MAX, PISTON_Y_MIN, ball_pos, ball_start, look_ahead_terminates,
};
use env_pistonball::policy::{Policy, PolicyKind};

fn paper(n: usize) -> Config {
    Config {
        n_pistons: n,
        ..Config::paper()
    }
}

#[test]
fn piston_range_has_17_discrete_levels() {
    let config = Config {
        random_rotate: false,
        ..paper(3)
    };
    let mut game = Game::new(&config, 0);
    let mut rewards = [0.0; 3];
    let mut levels = vec![game.piston_y()[0]];
    for _ in 0..30 {
        game.step(&[2.0, 1.0, 1.0], &mut rewards); // up
        levels.push(game.piston_y()[0]);
    }
    for _ in 0..30 {
        game.step(&[0.0, 1.0, 1.0], &mut rewards); // down
        levels.push(game.piston_y()[0]);
    }
    assert_eq!(
        levels.iter().cloned().fold(f32::INFINITY, f32::min),
        PISTON_Y_MIN
    );
    assert_eq!(levels.iter().cloned().fold(0.0, f32::max), PISTON_Y_MAX);
    assert_eq!((PISTON_Y_MIN, PISTON_Y_MAX), (427.0, 491.0));
    let mut distinct: Vec<i32> = levels.iter().map(|&y| y as i32).collect();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct, (0..17).map(|k| 427 + 4 * k).collect::<Vec<_>>());
    // Action 0 moves down on screen (y += 4), 2 up (y -= 4), 1 holds.
    let y = game.piston_y()[1];
    game.step(&[1.0, 2.0, 1.0], &mut rewards);
    assert_eq!(game.piston_y()[1], y - 4.0);
    game.step(&[1.0, 0.0, 1.0], &mut rewards);
    assert_eq!(game.piston_y()[1], y);
}

#[test]
fn initial_heights_are_in_the_lower_half() {
    let mut game = Game::new(&paper(20), 3);
    let mut seen = [false; 8];
    for _ in 0..20 {
        for &y in game.piston_y() {
            let d = PISTON_Y_MAX - y;
            assert!((0.0..=28.0).contains(&d) && d % 4.0 == 0.0, "offset {d}");
            seen[(d / 4.0) as usize] = true;
        }
        game.reset();
    }
    assert!(seen.iter().all(|&s| s), "all 8 offsets drawn: {seen:?}");
}

#[test]
fn ball_start_per_n_pistons() {
    assert_eq!(ball_start(20), (770.0, 410.0));
    assert_eq!(ball_start(15), (570.0, 410.0));
    assert_eq!(ball_start(2), (81.0, 410.0), "clamped to x >= 81");
    for (n, x0) in [(20, 770.0), (15, 570.0)] {
        let config = Config {
            random_rotate: false,
            ..paper(n)
        };
        let game = Game::new(&config, 9);
        assert_eq!(game.ball_position(), (x0, 410.0));
        assert_eq!(game.ball_angvel(), 0.0);
        assert_eq!(game.distance(), f64::from(x0 as i32 - 80));
    }
    // Random drop: integer offsets h in [-30, 30], v in [-15, 15].
    let config = Config {
        random_drop: true,
        ..paper(20)
    };
    let mut game = Game::new(&config, 5);
    let (mut min_h, mut max_h) = (i32::MAX, i32::MIN);
    for _ in 0..300 {
        let (x, y) = game.ball_position();
        assert_eq!((x.fract(), y.fract()), (0.0, 0.0));
        let (h, v) = (x as i32 - 770, y as i32 - 410);
        assert!(
            (-30..=30).contains(&h) && (-15..=15).contains(&v),
            "h {h} v {v}"
        );
        min_h = min_h.min(h);
        max_h = max_h.max(h);
        let w = game.ball_angvel().abs();
        assert!(w < 6.0 * std::f32::consts::PI + 1e-3, "angvel {w}");
        game.reset();
    }
    assert!(
        min_h < -20 && max_h > 20,
        "h spans its range: {min_h}..{max_h}"
    );
}

#[test]
fn continuous_actions_are_clipped_and_move_4a_px() {
    let config = Config {
        continuous: true,
        random_rotate: false,
        ..paper(4)
    };
    let mut game = Game::new(&config, 0);
    let mut r = [0.0; 4];
    for i in 0..4 {
        game.set_piston_y(i, 459.0);
    }
    game.step(&[0.5, -2.0, 3.0, -0.25], &mut r);
    assert_eq!(game.piston_y(), &[457.0, 463.0, 455.0, 460.0]);
    game.step(&[f32::NAN, 1.0, -1.0, 0.0], &mut r);
    assert_eq!(game.piston_y(), &[457.0, 459.0, 459.0, 460.0], "NaN holds");
    for _ in 0..20 {
        game.step(&[1.0, -1.0, 100.0, -100.0], &mut r);
    }
    assert_eq!(
        game.piston_y(),
        &[427.0, 491.0, 427.0, 491.0],
        "clamped to the range"
    );
}

/// Plays one heuristic episode; returns the per-cycle rewards of agent 0 and the last
/// step's flags.
fn heuristic_episode(game: &mut Game) -> (Vec<f32>, bool, bool) {
    let n = game.n_pistons();
    let mut policy = Policy::new(PolicyKind::Heuristic, 0);
    let (mut actions, mut rewards) = (vec![0.0; n], vec![0.0; n]);
    let mut history = vec![];
    loop {
        policy.act(game, &mut actions);
        let out = game.step(&actions, &mut rewards);
        assert!(
            rewards.iter().all(|&r| r == rewards[0]),
            "every agent gets the same reward"
        );
        history.push(rewards[0]);
        if out.terminated || out.truncated {
            return (history, out.terminated, out.truncated);
        }
    }
}

#[test]
fn reward_of_a_successful_episode() {
    for n in [15, 20] {
        let mut game = Game::new(&paper(n), 0);
        // The heuristic succeeds in most episodes; check the first successful one.
        let mut attempt = 0;
        let (rewards, p0, d0) = loop {
            let (d0, p0) = (game.distance(), game.ball_pos());
            let (rewards, terminated, _) = heuristic_episode(&mut game);
            if terminated {
                break (rewards, p0, d0);
            }
            attempt += 1;
            assert!(
                attempt < 10,
                "the heuristic succeeds within 10 episodes at n={n}"
            );
            game.reset();
        };
        assert_eq!(d0, f64::from(p0 - 40));
        let t = rewards.len();
        let quantum = 100.0 / d0;
        // Every non-terminal reward is k * 100 / D0 - 0.1; the terminal one has no penalty.
        for (step, &r) in rewards.iter().enumerate() {
            let penalty = if step + 1 == t { 0.0 } else { -0.1 };
            let k = (f64::from(r) - penalty) / quantum;
            assert!(
                (k - k.round()).abs() < 1e-3,
                "step {step}: reward {r} not quantised by 100/D0"
            );
        }
        let sum: f64 = rewards.iter().map(|&r| f64::from(r)).sum();
        let expected = 100.0 * f64::from(p0 - game.ball_pos()) / d0 - 0.1 * (t as f64 - 1.0);
        assert!((sum - expected).abs() < 1e-3, "sum {sum} vs {expected}");
        let ideal = 100.0 - 0.1 * (t as f64 - 1.0);
        assert!(
            (sum - ideal).abs() < 1.5,
            "sum {sum} vs 100 - 0.1 (T - 1) = {ideal}"
        );
    }
}

#[test]
fn look_ahead_termination_rule() {
    assert!(look_ahead_terminates(41, 0.0));
    assert!(
        look_ahead_terminates(40, 15.0),
        "moving right at 20 px/s or less still ends"
    );
    assert!(
        !look_ahead_terminates(40, 21.0),
        "sunk into the wall and moving right fast"
    );
    assert!(look_ahead_terminates(45, -80.0), "45 - 80/20 = 41");
    assert!(!look_ahead_terminates(45, -79.0));
    assert!(!look_ahead_terminates(42, 0.0));
    assert_eq!(DT, 0.05);
    assert_eq!(ball_pos(81.9), 41);
    assert_eq!(ball_pos(70.0), 40, "clipped to the wall line");
}

#[test]
fn termination_and_truncation_flags() {
    let n = 15;
    let hold = vec![1.0; n];
    let mut r = vec![0.0; n];
    // Truncation exactly at max_cycles (the hold policy never succeeds from here).
    let config = Config {
        random_rotate: false,
        max_cycles: 7,
        ..paper(n)
    };
    let mut game = Game::new(&config, 0);
    for cycle in 1..=7 {
        let out = game.step(&hold, &mut r);
        assert_eq!(out.truncated, cycle == 7, "cycle {cycle}");
        assert!(!out.terminated);
    }
    // Termination: the ball placed against the left wall, resting on flat pistons.
    let at_wall = |config: &Config| {
        let mut game = Game::new(config, 0);
        for i in 0..n {
            game.set_piston_y(i, PISTON_Y_MAX);
        }
        game.set_ball_state(81.5, 446.0, 0.0, 0.0, 0.0);
        game
    };
    let mut game = at_wall(&config);
    let out = game.step(&hold, &mut r);
    assert!(out.terminated && !out.truncated);
    assert!(
        r.iter().all(|&x| x > 0.0),
        "no time penalty on the terminal step: {r:?}"
    );
    // Both flags on the last cycle.
    let config = Config {
        max_cycles: 1,
        ..config
    };
    let mut game = at_wall(&config);
    let out = game.step(&hold, &mut r);
    assert!(out.terminated && out.truncated);
}

#[test]
fn local_ratio_weights_the_near_pistons() {
    let config = Config {
        random_rotate: false,
        local_ratio: 1.0,
        ..paper(15)
    };
    let mut game = Game::new(&config, 0);
    let mut policy = Policy::new(PolicyKind::Heuristic, 0);
    let (mut a, mut r) = (vec![0.0; 15], vec![0.0; 15]);
    let mut saw_local = false;
    for _ in 0..30 {
        let p_prev = game.ball_pos();
        policy.act(&game, &mut a);
        let out = game.step(&a, &mut r);
        let moved = p_prev - game.ball_pos();
        let nonzero: Vec<usize> = (0..15).filter(|&i| r[i] != 0.0).collect();
        if moved != 0 {
            saw_local = true;
            assert!(nonzero.len() <= 3, "at most 3 near pistons: {nonzero:?}");
            for &i in &nonzero {
                assert_eq!(r[i], 0.5 * moved as f32, "L = 0.5 (p_prev - p) raw px");
            }
        } else {
            assert!(nonzero.is_empty());
        }
        if out.terminated {
            break;
        }
    }
    assert!(saw_local);
}
