//! The environment against the reference's fixtures, hand-computed poses
//! and constructed endings.

use super::*;
use crate::consts::{LEG_H, LIDAR_RANGE, TERRAIN_HEIGHT};
use crate::startup;

const FIXTURES: &str = include_str!("../../tests/fixtures/reference.txt");

/// The fixture lines starting with `kind seed`, as numbers after those two.
fn fixture(kind: &str, seed: &str) -> Vec<Vec<f64>> {
    FIXTURES
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            (it.next() == Some(kind) && it.next() == Some(seed))
                .then(|| it.filter_map(|v| v.parse::<f64>().ok()).collect::<Vec<_>>())
        })
        .collect()
}

fn quiet() -> Config {
    Config {
        position_noise: 0.0,
        angle_noise: 0.0,
        ..Config::default()
    }
}

fn first_obs(config: &Config, seed: u64) -> (Game, Vec<f32>) {
    let mut game = Game::new(config, seed);
    let mut obs = vec![0.0; config.n_walkers * OBS_DIM];
    game.reset_with_seed(seed, &mut obs);
    (game, obs)
}

/// Moves every body of walker `i` by `(dx, dy)`.
fn shift_walker(game: &mut Game, i: usize, dx: f32, dy: f32) {
    let w = game.walkers[i].clone().expect("walker present");
    for b in std::iter::once(w.hull).chain(w.legs) {
        let body = &mut game.world.bodies[b];
        let t = body.translation();
        body.set_translation(Vector::new(t.x + dx, t.y + dy), true);
    }
}

fn set_package(game: &mut Game, x: f32, y: f32) {
    let body = &mut game.world.bodies[game.package];
    body.set_translation(Vector::new(x, y), true);
    body.set_linvel(Vector::ZERO, true);
}

fn step_zero(game: &mut Game) -> (Vec<f32>, Vec<f32>, StepStatus) {
    let n = game.n_walkers();
    let mut obs = vec![0.0; n * OBS_DIM];
    let mut rewards = vec![0.0; n];
    let status = game
        .step(&vec![0.0; n * ACT_DIM], &mut obs, &mut rewards)
        .expect("valid action");
    (obs, rewards, status)
}

#[test]
fn terrain_seed_words_and_reset_force_are_the_references_bit_for_bit() {
    for seed in ["0", "1", "7", "4294967301", "18446744073709551615"] {
        let s: u64 = seed.parse().unwrap();
        let words: Vec<f64> = crate::rng::seed_sequence_u64(s, 4)
            .iter()
            .map(|&w| w as f64)
            .collect();
        assert_eq!(words, fixture("seedseq", seed)[0], "seed {seed}");
        let mut rng = NumpyRng::new(s);
        let raw: Vec<f64> = (0..4).map(|_| rng.next_u64() as f64).collect();
        assert_eq!(raw, fixture("raw", seed)[0], "seed {seed}");
    }
    for seed in [0u64, 1, 7] {
        let game = Game::new(&Config::default(), seed);
        assert_eq!(
            game.terrain_y(),
            fixture("terrain", &seed.to_string())[0].as_slice()
        );
        assert_eq!(
            game.reset_force(),
            fixture("force", &seed.to_string())[0][0]
        );
    }
}

#[test]
fn bodies_have_the_reference_masses_and_inertias() {
    let game = Game::new(&Config::default(), 0);
    let w = game.walkers[0].clone().unwrap();
    let check = |b: RigidBodyHandle, mass: f32, inertia: f32| {
        let body = &game.world.bodies[b];
        assert!(
            (body.mass() - mass).abs() < 1e-4 * mass,
            "mass {} vs {mass}",
            body.mass()
        );
        let i = body.mass_properties().local_mprops.principal_inertia();
        assert!(
            (i - inertia).abs() < 2e-4 * inertia,
            "inertia {i} vs {inertia}"
        );
    };
    check(w.hull, 5.42222, 1.99940);
    check(w.legs[0], 0.30222, 0.03414);
    check(w.legs[1], 0.24178, 0.02680);
    check(game.package, 4.5714, 71.692);
    let com = game.world.bodies[w.hull].local_center_of_mass();
    assert!(
        (com.x + 0.0200).abs() < 1e-4 && (com.y + 0.0056).abs() < 1e-4,
        "{com:?}"
    );
}

#[test]
fn the_first_observation_is_the_references() {
    for seed in ["0", "1", "7"] {
        let (_, obs) = first_obs(&quiet(), seed.parse().unwrap());
        let expected = fixture("obs0", seed);
        assert_eq!(expected.len(), 3);
        for (i, e) in expected.iter().enumerate() {
            let got = &obs[i * OBS_DIM..(i + 1) * OBS_DIM];
            for (k, (&g, &r)) in got.iter().zip(e).enumerate() {
                // f32 geometry in rapier against Box2D's: lidar to 1e-5.
                assert!(
                    (f64::from(g) - r).abs() < 2e-5,
                    "seed {seed} walker {i} entry {k}: {g} vs {r}"
                );
            }
        }
    }
}

#[test]
fn the_reset_lidar_and_offsets_match_hand_computed_distances() {
    let config = quiet();
    let (_, obs) = first_obs(&config, 0);
    let o = &obs[..OBS_DIM];
    let hull_y = TERRAIN_HEIGHT + 2.0 * LEG_H;
    // Ray 0 goes straight down through the own upper leg (it holds the start,
    // so it is skipped) onto the top of the lower leg, tilted by 0.05 rad.
    let lower_top =
        TERRAIN_HEIGHT + 2.0 * LEG_H - 1.5 * LEG_H + 8.0 / 30.0 + LEG_H / 2.0 / 0.05f64.cos();
    assert!((f64::from(o[14]) - (hull_y - lower_top) / LIDAR_RANGE).abs() < 1e-5);
    // Rays 2-7 reach the flat start pad.
    for k in 2..8 {
        let expected = (hull_y - TERRAIN_HEIGHT) / (LIDAR_RANGE * (0.15 * k as f64).cos());
        assert!((f64::from(o[14 + k]) - expected).abs() < 1e-5, "ray {k}");
    }
    let l = config.package_length();
    let step = 10.0 * 14.0 / 30.0;
    let expected_team = [
        0.0,
        0.0,
        step / l,
        0.0,
        step / l,
        (3.0 * LEG_H - 2.0 * LEG_H) / l,
        0.0,
    ];
    for (k, e) in expected_team.iter().enumerate() {
        assert!((f64::from(o[24 + k]) - e).abs() < 1e-5, "entry {}", 24 + k);
    }
}

#[test]
fn a_constructed_pose_reads_as_computed_by_hand() {
    let config = quiet();
    let (mut game, _) = first_obs(&config, 0);
    // Walker 0 lifted by 1 m, moving, and its right knee bent 0.4 rad more.
    shift_walker(&mut game, 0, 0.0, 1.0);
    let w = game.walkers[0].clone().unwrap();
    {
        let hull = &mut game.world.bodies[w.hull];
        hull.set_linvel(Vector::new(1.5, -2.0), true);
        hull.set_angvel(0.5, true);
    }
    {
        let lower = &mut game.world.bodies[w.legs[3]];
        let angle = lower.rotation().angle();
        lower.set_rotation(Rotation::new(angle - 0.4), true);
        lower.set_angvel(3.0, true);
    }
    let mut obs = vec![0.0; 3 * OBS_DIM];
    game.observe(&mut obs);
    let o = &obs[..OBS_DIM];
    let close = |k: usize, v: f64| {
        assert!(
            (f64::from(o[k]) - v).abs() < 1e-5,
            "entry {k}: {} vs {v}",
            o[k]
        )
    };
    close(0, 0.0);
    close(1, 0.04 * 0.5);
    close(2, 0.12 * 1.5);
    close(3, 0.08 * -2.0);
    close(4, 0.0);
    close(11, 1.0 - 0.4);
    close(12, 3.0 / 6.0);
    let hull_y = TERRAIN_HEIGHT + 2.0 * LEG_H + 1.0;
    // Rays 4-6 clear the bent leg and reach the flat pad (ray 7 now meets
    // walker 1's legs, rays 0-3 the own legs).
    for k in 4..7 {
        close(
            14 + k,
            (hull_y - TERRAIN_HEIGHT) / (LIDAR_RANGE * (0.15 * k as f64).cos()),
        );
    }
    let l = config.package_length();
    close(26, 10.0 * 14.0 / 30.0 / l);
    close(27, -1.0 / l);
    close(29, (3.0 * LEG_H - 2.0 * LEG_H - 1.0) / l);
    // Walker 1 sees walker 0 one metre higher.
    close(24, 0.0);
    close(25, 0.0);
    assert!((f64::from(obs[OBS_DIM + 25]) - 1.0 / l).abs() < 1e-5);
}

#[test]
fn same_seed_and_actions_give_the_same_bytes() {
    let run = || {
        let config = Config::default();
        let mut game = Game::new(&config, 3);
        let mut actions_rng = NumpyRng::new(123);
        let mut obs = vec![0.0f32; 3 * OBS_DIM];
        let mut rewards = vec![0.0f32; 3];
        game.reset_with_seed(3, &mut obs);
        let mut bytes: Vec<u8> = obs.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut ends = 0;
        for _ in 0..300 {
            let actions: Vec<f32> = (0..12)
                .map(|_| actions_rng.uniform(-1.0, 1.0) as f32)
                .collect();
            let status = game.step(&actions, &mut obs, &mut rewards).unwrap();
            bytes.extend(obs.iter().chain(&rewards).flat_map(|v| v.to_le_bytes()));
            if status.ended() {
                ends += 1;
                game.reset(&mut obs);
                bytes.extend(obs.iter().flat_map(|v| v.to_le_bytes()));
            }
        }
        (bytes, ends)
    };
    let (a, ends) = run();
    let (b, _) = run();
    assert!(ends > 0, "the run should cross an episode end");
    assert_eq!(a, b);
    // And another seed gives another stream.
    let mut other = Game::new(&Config::default(), 4);
    let mut obs = vec![0.0f32; 3 * OBS_DIM];
    other.reset(&mut obs);
    let first: Vec<u8> = obs.iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_ne!(first, a[..first.len()]);
}

#[test]
fn every_reset_builds_a_fresh_world() {
    let config = Config::default();
    let mut game = Game::new(&config, 5);
    let bodies = game.world.bodies.len();
    let colliders = game.world.colliders.len();
    let terrain_before = game.terrain_y().to_vec();
    let mut obs = vec![0.0; 3 * OBS_DIM];
    let mut rewards = vec![0.0; 3];
    let mut steps = 0;
    loop {
        steps += 1;
        let status = game
            .step(&[1.0, -1.0, 0.5, 0.0].repeat(3), &mut obs, &mut rewards)
            .unwrap();
        if status.ended() {
            break;
        }
    }
    assert!(steps > 1);
    assert!(
        game.fallen().iter().any(|&f| f) || game.game_over() || game.frames() == config.max_cycles
    );
    game.reset(&mut obs);
    assert_eq!(
        (game.world.bodies.len(), game.world.colliders.len()),
        (bodies, colliders)
    );
    assert_eq!(game.frames(), 0);
    assert!(!game.game_over() && game.fallen().iter().all(|&f| !f));
    assert_ne!(
        game.terrain_y(),
        terrain_before.as_slice(),
        "the env stream continues"
    );
    for i in 0..3 {
        let o = &obs[i * OBS_DIM..i * OBS_DIM + 14];
        let expected = [
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        ];
        assert_eq!(o, expected.as_slice(), "walker {i}");
        let (x, y) = game.hull_position(i).unwrap();
        assert_eq!((x, y), (start_x(i) as f32 as f64, INIT_Y_F32));
    }
    assert_eq!(
        game.package_pose().0,
        package::start(&[start_x(0), start_x(1), start_x(2)]).0 as f32 as f64
    );
}

const INIT_Y_F32: f64 = crate::consts::INIT_Y as f32 as f64;

#[test]
fn a_hull_on_the_ground_is_a_fall_that_ends_the_episode_for_all() {
    let (mut game, _) = first_obs(&quiet(), 0);
    // Walker 0's hull (and its legs) dropped into the terrain.
    shift_walker(&mut game, 0, 0.0, -(2.0 * LEG_H) as f32);
    let (obs, rewards, status) = step_zero(&mut game);
    assert!(game.fallen()[0], "hull contact with the terrain is a fall");
    assert!(status.terminated && !status.success && !status.truncated);
    // -(10 + 100 + 100 + 100) / 3 plus the small posture and progress terms.
    for r in &rewards {
        assert!((f64::from(*r) + 310.0 / 3.0).abs() < 1.0, "{rewards:?}");
    }
    assert_eq!(rewards[0], rewards[1]);
    // The terminal observation is real (taken before the removal) ...
    assert!(obs[..OBS_DIM].iter().any(|&v| v != 0.0));
    // ... and the bodies are gone after it.
    assert_eq!(game.hull_position(0), None);
    assert!(game.hull_position(1).is_some());
}

#[test]
fn without_terminate_on_fall_only_the_fallen_walker_stops() {
    let config = Config {
        terminate_on_fall: false,
        ..quiet()
    };
    let (mut game, _) = first_obs(&config, 0);
    shift_walker(&mut game, 0, 0.0, -(2.0 * LEG_H) as f32);
    let (_, rewards, status) = step_zero(&mut game);
    assert!(!status.ended());
    assert!(
        rewards
            .iter()
            .all(|r| (f64::from(*r) + 110.0 / 3.0).abs() < 1.0),
        "{rewards:?}"
    );
    let (obs, rewards, status) = step_zero(&mut game);
    assert!(!status.ended());
    assert_eq!(rewards[0], 0.0, "a done agent receives nothing");
    assert!(obs[..OBS_DIM].iter().all(|&v| v == 0.0));
    // The fallen slot still weighs in the shared mean (reference 1.8).
    assert!(
        (f64::from(rewards[1]) + 110.0 / 3.0).abs() < 1.0,
        "{rewards:?}"
    );
}

#[test]
fn the_package_on_the_ground_fails_and_past_the_goal_succeeds() {
    let (mut game, _) = first_obs(&quiet(), 0);
    let (x, _, _) = game.package_pose();
    set_package(&mut game, x as f32, (TERRAIN_HEIGHT + 0.1) as f32);
    let (_, rewards, status) = step_zero(&mut game);
    assert!(game.game_over());
    assert!(status.terminated && !status.success);
    assert!(
        rewards.iter().all(|r| (f64::from(*r) + 100.0).abs() < 1.0),
        "{rewards:?}"
    );

    let (mut game, _) = first_obs(&quiet(), 0);
    let goal = game.config().goal_x();
    set_package(&mut game, (goal + 0.5) as f32, 20.0);
    let (_, rewards, status) = step_zero(&mut game);
    assert!(status.terminated && status.success && !game.game_over());
    let progress = 130.0 / 30.0 * (goal + 0.5 - x);
    assert!(
        rewards
            .iter()
            .all(|r| (f64::from(*r) - progress).abs() < 0.5),
        "{rewards:?} vs {progress}"
    );
}

#[test]
fn the_cap_terminates_as_v9_or_truncates_as_v10() {
    for truncates in [false, true] {
        let config = Config {
            max_cycles: 3,
            max_cycles_truncates: truncates,
            ..Config::default()
        };
        let mut game = Game::new(&config, 0);
        for t in 1..=3 {
            let (_, _, status) = step_zero(&mut game);
            assert_eq!(status.ended(), t == 3, "step {t}");
            if t == 3 {
                assert_eq!(
                    (status.terminated, status.truncated),
                    (!truncates, truncates)
                );
            }
        }
    }
}

#[test]
fn actions_are_clipped_and_bad_ones_rejected() {
    let run = |a: [f32; 4]| {
        let mut game = Game::new(&Config::default(), 2);
        let mut obs = vec![0.0; 3 * OBS_DIM];
        let mut rewards = vec![0.0; 3];
        for _ in 0..10 {
            game.step(&a.repeat(3), &mut obs, &mut rewards).unwrap();
        }
        obs
    };
    assert_eq!(run([7.0, -3.0, 1.5, -1e9]), run([1.0, -1.0, 1.0, -1.0]));
    assert_ne!(run([0.5, -0.5, 0.5, -0.5]), run([1.0, -1.0, 1.0, -1.0]));
    let mut game = Game::new(&Config::default(), 2);
    let mut obs = vec![0.0; 3 * OBS_DIM];
    let mut rewards = vec![0.0; 3];
    let mut a = vec![0.0; 12];
    a[6] = f32::NAN;
    assert_eq!(
        game.step(&a, &mut obs, &mut rewards),
        Err(ActionError::NaN {
            index: 6,
            walker: 1,
            joint: 2
        })
    );
    assert_eq!(
        game.step(&[0.0; 11], &mut obs, &mut rewards),
        Err(ActionError::Length {
            expected: 12,
            got: 11
        })
    );
}

#[test]
fn the_package_falls_freely_until_it_meets_the_hulls() {
    let (mut game, _) = first_obs(&quiet(), 0);
    let (_, y0, _) = game.package_pose();
    // Box2D's symplectic Euler, one velocity kick per step (not rapier's one
    // per sub-step, `physics::kick_gravity`): y0 - g dt^2 k (k + 1) / 2.
    let dt = 0.02;
    for k in 1..=15u32 {
        step_zero(&mut game);
        let (_, y, angle) = game.package_pose();
        let k = f64::from(k);
        let expected = y0 - 10.0 * dt * dt * k * (k + 1.0) / 2.0;
        assert!((y - expected).abs() < 1e-4, "step {k}: {y} vs {expected}");
        assert!(angle.abs() < 1e-6);
    }
}

/// Box2D closes the reset pose's gaps by position alone: after step 1 no
/// walker body moves faster than gravity's 0.2 m/s (0.009 rad/s turning),
/// measured by scripts/multiwalker_probe/startup.py. Rapier's velocity
/// solver would launch the hulls; the start-up projection must not.
#[test]
fn the_first_step_closes_the_reset_gaps_without_a_launch() {
    for seed in [0, 1, 7] {
        let (mut game, _) = first_obs(&quiet(), seed);
        step_zero(&mut game);
        for i in 0..game.n_walkers() {
            let w = game.walkers[i].clone().expect("walker present");
            for j in &w.joints {
                let joint = &game.world.impulse_joints.get(j.handle).expect("joint").data;
                let at = |h: RigidBodyHandle, anchor: Vector| {
                    let body = &game.world.bodies[h];
                    let (s, c) = body.rotation().angle().sin_cos();
                    let t = body.translation();
                    Vector::new(
                        t.x + c * anchor.x - s * anchor.y,
                        t.y + s * anchor.x + c * anchor.y,
                    )
                };
                let a = at(j.body_a, joint.local_frame1.translation);
                let b = at(j.body_b, joint.local_frame2.translation);
                assert!(
                    (a - b).length() < 0.02,
                    "seed {seed} walker {i}: gap {a:?} {b:?}"
                );
            }
            for (k, b) in game
                .walker_bodies(i)
                .expect("walker present")
                .iter()
                .enumerate()
            {
                let speed = b[3].hypot(b[4]);
                assert!(speed < 0.5, "seed {seed} walker {i} body {k}: {speed} m/s");
                assert!(
                    b[5].abs() < 1.0,
                    "seed {seed} walker {i} body {k}: {} rad/s",
                    b[5]
                );
            }
        }
        assert!((game.package_vy() + 0.2).abs() < 1e-4);
    }
}

/// The start-up's replay of Box2D's first two position solves against the
/// reference's poses after steps 1 and 2 (seed 0, walker 0, zero action;
/// scripts/multiwalker_probe/startup.py). Box2D's poses also hold gravity's
/// 4 mm in step 1 and its motors' and gravity's millimetres in step 2, which
/// the replay leaves out; the tolerances cover those.
#[test]
fn the_start_up_replays_box2ds_first_two_steps_on_flat_ground() {
    let (game, _) = first_obs(&quiet(), 0);
    let w = game.walkers[0].clone().expect("walker present");
    let replay = startup::replay(&game.world, &w, &game.terrain_y);
    // [hull, upper(-1), lower(-1), upper(+1), lower(+1)]: x, y, angle.
    let step1 = [
        (4.6637, 5.6843, 0.0027),
        (4.6897, 4.8524, 0.0448),
        (4.6503, 3.9224, -0.0950),
        (4.7127, 4.8530, 0.0852),
        (4.6723, 3.9203, -0.0610),
    ];
    let step2 = [
        (4.6483, 5.7324, -0.0052),
        (4.8565, 4.9401, 0.3804),
        (4.7928, 3.9179, -0.5048),
        (4.8587, 4.9402, 0.3831),
        (4.7986, 3.9178, -0.5005),
    ];
    for (stage, got, want, metres, radians) in [
        ("step 1", replay.step1, step1, 0.007, 0.005),
        ("step 2", replay.step2, step2, 0.012, 0.025),
    ] {
        for (k, (g, r)) in got.iter().zip(&want).enumerate() {
            let d = (g.0 - r.0).hypot(g.1 - r.1);
            assert!(d < metres, "{stage} body {k}: {g:?} vs {r:?}");
            assert!(
                (g.2 - r.2).abs() < radians,
                "{stage} body {k}: {g:?} vs {r:?}"
            );
        }
    }
}

/// The lidar the plain way: every collider but the package cast with its
/// pose, no culling, no box test; what `lidar::scan` must equal.
fn scan_every_collider(game: &Game, origin: (f64, f64)) -> [f64; crate::consts::N_LIDAR] {
    let mut out = [1.0; crate::consts::N_LIDAR];
    for (k, fraction) in out.iter_mut().enumerate() {
        let (dx, dy) = lidar::direction(k);
        let ray = Ray::new(
            Vector::new(origin.0 as f32, origin.1 as f32),
            Vector::new(dx as f32, dy as f32),
        );
        let best = game
            .world
            .colliders
            .iter()
            .filter(|(_, c)| {
                crate::physics::Tag::decode(c.user_data) != Some(crate::physics::Tag::Package)
            })
            .filter_map(|(_, c)| {
                let pose = crate::physics::collider_pose(&game.world, c)?;
                let toi = c.shape().cast_ray(&pose, &ray, 1.0, true)?;
                (toi > 0.0).then_some(toi)
            })
            .fold(1.0f32, f32::min);
        *fraction = f64::from(best);
    }
    out
}

/// The scan's culling (terrain segments under the ray, walkers near it, a
/// box test before each part's polygon cast) changes no reading: bit for
/// bit the plain cast over every collider, every step of random episodes.
#[test]
fn the_culled_lidar_reads_as_casting_every_collider() {
    let mut rng = crate::rng::NumpyRng::new(11);
    let mut compared = 0;
    for seed in 0..4 {
        let (mut game, _) = first_obs(&Config::default(), seed);
        let n = game.n_walkers();
        let mut obs = vec![0.0; n * OBS_DIM];
        let mut rewards = vec![0.0; n];
        for _ in 0..150 {
            let actions: Vec<f32> = (0..n * ACT_DIM)
                .map(|_| rng.uniform(-1.0, 1.0) as f32)
                .collect();
            let present: Vec<bool> = (0..n).map(|i| game.hull_position(i).is_some()).collect();
            let status = game.step(&actions, &mut obs, &mut rewards).expect("valid");
            // A walker that fell is removed after the scans, so the world
            // the scans saw is gone: nothing to cast against then.
            let removed = (0..n).any(|i| present[i] && game.hull_position(i).is_none());
            for i in (0..n).filter(|_| !removed) {
                let Some(origin) = game.hull_position(i) else {
                    continue;
                };
                let scan = game.scans[i];
                assert_eq!(scan.origin, origin);
                assert_eq!(
                    scan.fractions,
                    scan_every_collider(&game, origin),
                    "seed {seed} walker {i}"
                );
                compared += scan.fractions.iter().filter(|&&f| f < 1.0).count();
            }
            if status.ended() {
                break;
            }
        }
    }
    assert!(compared > 500, "only {compared} rays hit anything");
}
