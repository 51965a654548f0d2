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
    assert!(
        rest_pen.abs() < 0.5,
        "resting penetration about the 0.1-px slop: {rest_pen}"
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
    // Chipmunk removes ~37% of the overlap per step: the README's
    // 2.54 -> 1.61 -> 1.02 px, each to 0.01 px (its rounding plus a margin
    // for float summation order; a changed softness moves them by more).
    for (step, want) in [2.54f32, 1.61, 1.02].into_iter().enumerate() {
        assert!(
            (overlaps[step] - want).abs() <= 0.01,
            "sub-step {}: overlap {} px, the README says {want}: {overlaps:?}",
            step + 1,
            overlaps[step]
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
