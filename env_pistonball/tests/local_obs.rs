//! `obs_mode = "local"`: the features of what a piston's crop shows.

use env_pistonball::config::{Config, ObsDtype, ObsMode};
use env_pistonball::game::Game;
use env_pistonball::local_obs::{N_FEATURES, ball_in_crop, features};

/// Five pistons at known heights: 491, 487, 459, 427, 475 (heights -1, -0.875, 0, 1, -0.5).
fn game() -> Game {
    let config = Config {
        n_pistons: 5,
        random_rotate: false,
        ..Config::paper()
    };
    let mut game = Game::new(&config, 0);
    for (i, y) in [491.0, 487.0, 459.0, 427.0, 475.0].into_iter().enumerate() {
        game.set_piston_y(i, y);
    }
    game
}

#[test]
fn layout_is_13_f32() {
    let config = Config {
        obs_mode: ObsMode::Local,
        ..Config::paper()
    };
    let layout = config.obs_layout();
    assert_eq!(
        (layout.dtype, layout.shape.clone(), layout.bytes_per_agent),
        (ObsDtype::F32, vec![N_FEATURES], 13 * 4)
    );
    let mut c = Config::paper();
    c.set("obs_mode", "local").unwrap();
    assert_eq!(c.obs_mode, ObsMode::Local);
    assert!(
        c.set("obs_mode", "loc")
            .unwrap_err()
            .to_string()
            .contains("local")
    );
}

/// Piston 3's crop spans x in [120, 240): the disc (radius 40) is inside it for
/// 80 < x < 280. Values at the edges, computed by hand.
#[test]
fn ball_entering_and_leaving_the_crop() {
    let mut g = game();
    let pi6 = 6.0 * std::f32::consts::PI;
    // Just inside the left edge.
    g.set_ball_state(80.5, 300.0, -100.0, 50.0, 3.0);
    let f = features(&g, 3);
    let want = [
        1.0,
        0.0,
        0.0,
        -0.5,
        0.0, // own 427, left 459, no wall, right 475, no wall
        1.0,
        -0.995,
        -1.1,
        -0.5,
        0.25,
        3.0 / pi6,
        0.0,
        1.0,
    ];
    for (k, (a, b)) in f.iter().zip(want).enumerate() {
        assert!((a - b).abs() < 1e-6, "feature {k}: {a} vs {b} ({f:?})");
    }
    // Exactly touching the edge is not inside; the ball features are then all zero.
    g.set_ball_state(80.0, 300.0, -100.0, 50.0, 3.0);
    let f = features(&g, 3);
    assert_eq!(f[5..], [0.0; 8], "{f:?}");
    assert_eq!(f[..5], [1.0, 0.0, 0.0, -0.5, 0.0]);
    // The right edge.
    g.set_ball_state(279.5, 300.0, 20.0, 0.0, -1.0);
    let f = features(&g, 3);
    assert_eq!(f[5], 1.0);
    assert!((f[6] - 0.995).abs() < 1e-6, "{f:?}");
    g.set_ball_state(280.0, 300.0, 20.0, 0.0, -1.0);
    assert_eq!(features(&g, 3)[5..], [0.0; 8]);
    // Vertically the crop stops at row 497 (the ball is never that low in play).
    assert!(ball_in_crop(3, 180.0, 536.9));
    assert!(!ball_in_crop(3, 180.0, 537.0));
    assert!(ball_in_crop(3, 180.0, 0.1));
    assert!(!ball_in_crop(3, 180.0, 0.0));
}

/// A piston far from the ball gets exactly the no-ball features; the end pistons see
/// a wall on their outer side.
#[test]
fn far_pistons_and_walls() {
    let mut g = game();
    g.set_ball_state(279.5, 300.0, 20.0, 0.0, -1.0);
    // Piston 0: crop [0, 120), far from x = 279.5.
    let f = features(&g, 0);
    assert_eq!(
        f,
        [
            -1.0, 0.0, 1.0, -0.875, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        ]
    );
    // Piston 4 (last): right wall.
    g.set_ball_state(81.0, 300.0, 0.0, 0.0, 0.0);
    let f = features(&g, 4);
    assert_eq!(
        f,
        [
            -0.5, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        ]
    );
}

/// The angle's sin and cos follow the ball's accumulated angle.
#[test]
fn angle_is_shown_as_sin_and_cos() {
    let mut g = game();
    g.set_ball_state(180.0, 200.0, 0.0, 0.0, 10.0);
    for _ in 0..4 {
        g.physics_step();
    }
    let s = g.ball_state();
    assert!(s.angle.abs() > 1.0, "it turned: {}", s.angle);
    let f = features(&g, 3);
    assert!((f[11] - s.angle.sin()).abs() < 1e-6 && (f[12] - s.angle.cos()).abs() < 1e-6);
}
