//! The contact model: pushes by position correction (no launch), resting penetration
//! about the slop, Chipmunk-like decay of an overlap.

use env_pistonball::config::Config;
use env_pistonball::game::{Game, PISTON_Y_MAX};

/// A game with every piston at the bottom and the ball resting on them, settled.
fn settled_game() -> Game {
    let mut config = Config::paper();
    config.random_rotate = false;
    let mut game = Game::new(&config, 1);
    for i in 0..config.n_pistons {
        game.set_piston_y(i, PISTON_Y_MAX);
    }
    // Centre the ball over a piston's middle (x = 60 + 40 * 7), resting: its bottom
    // touches the piston top at 491 - 5 = 486.
    game.set_ball_state(340.0, 446.0, 0.0, 0.0, 0.0);
    for _ in 0..200 {
        game.physics_step();
    }
    game
}

#[test]
fn contact_bias_test() {
    let mut game = settled_game();
    let (x, y) = game.ball_position();
    let rest_pen = y + 40.0 - 486.0;
    eprintln!("rest x {x} y {y} penetration {rest_pen}");
    assert!(
        (x - 340.0).abs() < 0.5,
        "ball stays over the piston middle: {x}"
    );
    // Chipmunk leaves the first 0.1 px (its collision slop) uncorrected: the reference
    // ball rests at y = 446.1 on a piston at 491.
    assert!(
        (rest_pen - 0.1).abs() < 0.03,
        "resting penetration is the 0.1-px slop: {rest_pen}"
    );
    // Teleport piston 7 up by 4 px into the ball and watch the overlap decay.
    game.set_piston_y(7, PISTON_Y_MAX - 4.0);
    let mut overlaps = vec![];
    let mut max_vy_up = 0.0f32;
    for _ in 0..10 {
        game.physics_step();
        let (_, y) = game.ball_position();
        overlaps.push(y + 40.0 - 482.0);
        max_vy_up = max_vy_up.max(-game.ball_velocity().1);
    }
    eprintln!("overlaps {overlaps:?} max upward v {max_vy_up}");
    // Chipmunk moves the ball before it finds the new contact, so the step in which
    // the piston arrived leaves the ball where it was (the reported pose is the one
    // before the step); from the next step on it removes 1 - 0.0001^(1/20) = 36.9% of
    // the overlap beyond the slop per step (4.1 px -> 2.63 -> 1.70).
    assert!(
        (overlaps[0] - (4.0 + rest_pen)).abs() < 0.01,
        "not moved in the step the piston arrived: {overlaps:?}"
    );
    for k in 0..4 {
        let want = 0.1 + (overlaps[k] - 0.1) * (1.0 - 0.369);
        assert!(
            (overlaps[k + 1] - want).abs() < 0.05,
            "step {k}: decay like Chipmunk's bias: {overlaps:?}"
        );
    }
    assert!(
        overlaps[9] < 0.5,
        "a 4-px push is absorbed within 10 sub-steps: {overlaps:?}"
    );
    // No launch: the ball's real velocity stays small (it is pushed, not thrown).
    assert!(
        max_vy_up < 20.0,
        "no launch: upward velocity {max_vy_up} px/s"
    );
}

/// The reference has no angular-velocity cap and draws up to 18.85 rad/s (rapier
/// capped it at pi/4 rad per step, 15.71 rad/s at dt = 1/20). A ball in free flight
/// keeps its spin, and its angle turns by w dt in every step, starting with the first
/// (Chipmunk moves the bodies before it solves).
#[test]
fn no_angular_velocity_cap() {
    let mut config = Config::paper();
    config.random_rotate = false;
    let mut game = Game::new(&config, 0);
    game.set_ball_state(300.0, 200.0, 0.0, 0.0, -18.8);
    for _ in 0..3 {
        game.physics_step();
    }
    assert_eq!(game.ball_angvel(), -18.8);
    // The angle accumulates (pymunk's `angle` is not wrapped).
    let angle = game.ball_angle();
    assert!((angle - 3.0 * -18.8 * 0.05).abs() < 1e-4, "{angle}");
}
