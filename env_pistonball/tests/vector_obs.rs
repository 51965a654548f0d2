//! The vector features stay within [-1, 1] (as the README says) and carry the signal a policy needs.

use env_pistonball::config::Config;
use env_pistonball::game::{Game, piston_centre_x};
use env_pistonball::policy::{Policy, PolicyKind};
use env_pistonball::vector_obs::{N_FEATURES, features};

#[test]
fn features_are_normalised_over_played_episodes() {
    let mut max_abs = [0.0f32; N_FEATURES];
    for (kind, n) in [
        (PolicyKind::Heuristic, 15),
        (PolicyKind::Random, 20),
        (PolicyKind::Heuristic, 20),
    ] {
        let config = Config {
            n_pistons: n,
            ..Config::paper()
        };
        let mut game = Game::new(&config, 4);
        let mut policy = Policy::new(kind, 4);
        let (mut a, mut r) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..6 {
            loop {
                for i in 0..n {
                    for (m, f) in max_abs.iter_mut().zip(features(&game, i)) {
                        assert!(f.is_finite());
                        *m = m.max(f.abs());
                    }
                }
                policy.act(&game, &mut a);
                let out = game.step(&a, &mut r);
                if out.terminated || out.truncated {
                    break;
                }
            }
            game.reset();
        }
    }
    eprintln!("max |feature|: {max_abs:?}");
    for (k, m) in max_abs.iter().enumerate() {
        assert!(
            *m <= 1.0,
            "feature {k} reaches {m}: the README promises [-1, 1]"
        );
    }
}

#[test]
fn features_describe_the_piston_and_the_ball() {
    let config = Config {
        n_pistons: 5,
        random_rotate: false,
        ..Config::paper()
    };
    let mut game = Game::new(&config, 0);
    for (i, y) in [491.0, 459.0, 427.0, 475.0, 443.0].into_iter().enumerate() {
        game.set_piston_y(i, y);
    }
    game.set_ball_state(150.0, 300.0, -100.0, 50.0, 3.0);
    let f = features(&game, 2);
    assert_eq!(
        &f[..5],
        &[1.0, 0.0, -0.5, -1.0, 0.5],
        "own, left, right, left 2, right 2"
    );
    assert_eq!(f[5], ((150.0 - piston_centre_x(2)) / 80.0).clamp(-1.0, 1.0));
    assert_eq!(f[5], 0.125);
    assert_eq!((f[9], f[10]), (-0.5, 0.25));
    assert_eq!((f[13], f[14]), (0.0, 0.0));
    let f0 = features(&game, 0);
    assert_eq!(
        (f0[1], f0[13]),
        (f0[0], 1.0),
        "the leftmost piston sees itself as left neighbour"
    );
    assert_eq!(features(&game, 4)[14], 1.0);
}
