//! The batched API: buffers, auto-reset, statistics, and equality with single games.

use env_pistonball::batch::{BatchEnv, EpisodeStats, OwnedBuffers};
use env_pistonball::config::{Config, ObsMode};
use env_pistonball::game::Game;
use env_pistonball::policy::{Policy, PolicyKind};
use env_pistonball::vector_obs;

/// Everything a batch produced over `steps` steps under a seeded random policy.
#[derive(PartialEq, Debug)]
struct Trace {
    obs: Vec<Vec<u8>>,
    rewards: Vec<Vec<f32>>,
    flags: Vec<(Vec<u8>, Vec<u8>)>,
    finished: Vec<EpisodeStats>,
}

/// Random actions that depend only on (env seed, step), so sub-batches get the same.
fn actions_for(seeds: &[u64], step: usize, n: usize) -> Vec<f32> {
    let mut out = vec![];
    for &s in seeds {
        let mut x = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(step as u64 * 1442695040888963407);
        for _ in 0..n {
            x ^= x >> 33;
            x = x.wrapping_mul(0xff51afd7ed558ccd);
            out.push((x % 3) as f32);
        }
    }
    out
}

fn trace(config: &Config, seeds: &[u64], steps: usize) -> Trace {
    let mut batch = BatchEnv::new(config, seeds).unwrap();
    let mut buf = OwnedBuffers::for_batch(&batch);
    batch.reset(buf.view());
    let mut t = Trace {
        obs: vec![buf.obs.clone()],
        rewards: vec![],
        flags: vec![],
        finished: vec![],
    };
    let mut finished = vec![];
    for step in 0..steps {
        batch.step(
            &actions_for(seeds, step, batch.n_agents()),
            buf.view(),
            &mut finished,
        );
        t.obs.push(buf.obs.clone());
        t.rewards.push(buf.rewards.clone());
        t.flags
            .push((buf.terminated.clone(), buf.truncated.clone()));
    }
    t.finished = finished;
    t
}

fn short(n: usize, mode: ObsMode) -> Config {
    Config {
        n_pistons: n,
        max_cycles: 12,
        obs_mode: mode,
        ..Config::paper()
    }
}

#[test]
fn same_seed_is_bit_identical_and_seeds_differ() {
    let config = short(5, ObsMode::Vector);
    let a = trace(&config, &[1, 2], 30);
    let b = trace(&config, &[1, 2], 30);
    assert_eq!(a, b);
    let c = trace(&config, &[3, 4], 30);
    assert_ne!(a.obs, c.obs);
    assert_ne!(a.rewards, c.rewards);
}

#[test]
fn sub_batches_reproduce_the_full_batch() {
    let config = short(4, ObsMode::Vector);
    let seeds = [10, 11, 12, 13];
    let full = trace(&config, &seeds, 30);
    let part = trace(&config, &seeds[1..3], 30);
    let env_bytes = 4 * vector_obs::BYTES_PER_AGENT;
    for (f, p) in full.obs.iter().zip(&part.obs) {
        assert_eq!(&f[env_bytes..3 * env_bytes], &p[..]);
    }
    for (f, p) in full.rewards.iter().zip(&part.rewards) {
        assert_eq!(&f[4..12], &p[..]);
    }
    let shifted: Vec<EpisodeStats> = full
        .finished
        .iter()
        .filter(|e| (1..3).contains(&e.env))
        .map(|e| EpisodeStats {
            env: e.env - 1,
            ..*e
        })
        .collect();
    assert_eq!(shifted, part.finished);
}

#[test]
fn batch_equals_single_games() {
    // A batch of heuristic-driven environments matches Game stepped by hand.
    let config = Config {
        n_pistons: 6,
        max_cycles: 40,
        ..Config::paper()
    };
    let seeds = [7u64, 8];
    let mut batch = BatchEnv::new(&config, &seeds).unwrap();
    let mut singles: Vec<Game> = seeds.iter().map(|&s| Game::new(&config, s)).collect();
    let mut buf = OwnedBuffers::for_batch(&batch);
    batch.reset(buf.view());
    for g in &mut singles {
        g.reset();
    }
    let mut policy = Policy::new(PolicyKind::Heuristic, 0);
    let mut finished = vec![];
    let (mut actions, mut r, mut obs) = (vec![0.0; 12], vec![0.0; 6], vec![0u8; 6 * 60]);
    let mut episodes = 0;
    for _ in 0..100 {
        for (e, g) in singles.iter().enumerate() {
            policy.act(g, &mut actions[e * 6..(e + 1) * 6]);
        }
        batch.step(&actions, buf.view(), &mut finished);
        for (e, g) in singles.iter_mut().enumerate() {
            let out = g.step(&actions[e * 6..(e + 1) * 6], &mut r);
            assert_eq!(&buf.rewards[e * 6..(e + 1) * 6], &r[..]);
            assert_eq!(buf.terminated[e], u8::from(out.terminated));
            assert_eq!(buf.truncated[e], u8::from(out.truncated));
            vector_obs::write(g, &mut obs);
            if out.terminated || out.truncated {
                assert_eq!(
                    &buf.final_obs[e * 360..(e + 1) * 360],
                    &obs[..],
                    "final obs"
                );
                g.reset();
                vector_obs::write(g, &mut obs);
                episodes += 1;
            }
            assert_eq!(&buf.obs[e * 360..(e + 1) * 360], &obs[..]);
        }
    }
    assert_eq!(finished.len(), episodes);
    assert!(episodes >= 4, "several auto-resets exercised: {episodes}");
}

#[test]
fn episode_stats_match_the_rewards() {
    let config = short(3, ObsMode::Vector);
    let mut batch = BatchEnv::new(&config, &[0, 1, 2]).unwrap();
    let mut buf = OwnedBuffers::for_batch(&batch);
    batch.reset(buf.view());
    let mut sums = [0.0f64; 3];
    let mut lengths = [0u32; 3];
    let mut finished = vec![];
    for step in 0..12 {
        let before = finished.len();
        batch.step(&actions_for(&[0, 1, 2], step, 3), buf.view(), &mut finished);
        for e in 0..3 {
            sums[e] += buf.rewards[e * 3..e * 3 + 3]
                .iter()
                .map(|&r| f64::from(r))
                .sum::<f64>()
                / 3.0;
            lengths[e] += 1;
        }
        for s in &finished[before..] {
            assert_eq!(s.length, lengths[s.env]);
            assert!((f64::from(s.ret) - sums[s.env]).abs() < 1e-4);
            assert_eq!(s.success, buf.terminated[s.env] == 1);
            sums[s.env] = 0.0;
            lengths[s.env] = 0;
        }
    }
    // max_cycles 12: every environment has finished by step 12.
    for e in 0..3 {
        assert!(finished.iter().any(|s| s.env == e), "env {e} finished");
    }
}

#[test]
fn same_physics_in_every_observation_mode() {
    let seeds = [21u64, 22];
    let vector = trace(&short(4, ObsMode::Vector), &seeds, 15);
    for mode in [ObsMode::Pixels, ObsMode::Pixels64] {
        let a = trace(&short(4, mode), &seeds, 15);
        let b = trace(&short(4, mode), &seeds, 15);
        assert_eq!(a, b, "{mode:?} is deterministic");
        assert_eq!(a.rewards, vector.rewards, "{mode:?} has the same rewards");
        assert_eq!(a.flags, vector.flags);
        assert_eq!(a.finished, vector.finished);
        assert_ne!(
            a.obs[0], a.obs[3],
            "{mode:?} observations change as the ball moves"
        );
    }
}

/// `reseed` puts one environment exactly where a fresh batch on the new seed
/// starts (what a restarted worker holds), in every observation mode, and
/// leaves the other environments alone.
#[test]
fn reseed_equals_a_fresh_batch_on_the_new_seed() {
    for mode in [ObsMode::Vector, ObsMode::Pixels64] {
        let config = short(4, mode);
        let mut batch = BatchEnv::new(&config, &[1, 2]).unwrap();
        let mut buf = OwnedBuffers::for_batch(&batch);
        batch.reset(buf.view());
        let mut finished = vec![];
        for step in 0..7 {
            batch.step(&actions_for(&[1, 2], step, 4), buf.view(), &mut finished);
        }
        let env_bytes = 4 * batch.bytes_per_agent();
        let untouched = buf.obs[..env_bytes].to_vec();
        batch.reseed(1, 99, &mut buf.obs[env_bytes..]);
        assert_eq!(&buf.obs[..env_bytes], &untouched[..]);

        let mut fresh = BatchEnv::new(&config, &[99]).unwrap();
        let mut fbuf = OwnedBuffers::for_batch(&fresh);
        fresh.reset(fbuf.view());
        assert_eq!(
            &buf.obs[env_bytes..],
            &fbuf.obs[..],
            "{mode:?}: first observation"
        );
        let mut fresh_finished = vec![];
        for step in 0..20 {
            // Environment 1 gets the actions the fresh batch's env 0 gets.
            let mut actions = actions_for(&[1], step, 4);
            actions.extend(actions_for(&[99], step, 4));
            batch.step(&actions, buf.view(), &mut finished);
            fresh.step(
                &actions_for(&[99], step, 4),
                fbuf.view(),
                &mut fresh_finished,
            );
            assert_eq!(
                &buf.obs[env_bytes..],
                &fbuf.obs[..],
                "{mode:?}: step {step}"
            );
            assert_eq!(
                &buf.rewards[4..],
                &fbuf.rewards[..],
                "{mode:?}: step {step}"
            );
        }
        // Its episodes continue the new stream (episode statistics included).
        assert!(!fresh_finished.is_empty());
        let env1: Vec<EpisodeStats> = finished
            .iter()
            .filter(|e| e.env == 1)
            .map(|e| EpisodeStats { env: 0, ..*e })
            .collect();
        assert!(
            env1.ends_with(&fresh_finished),
            "{env1:?} vs {fresh_finished:?}"
        );
    }
}
