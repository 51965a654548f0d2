//! One Multiwalker environment: a fresh rapier world per episode, the step
//! (motors, one physics step, contacts, observations, rules, removal), and
//! the episode's flags.

use rapier2d::prelude::*;

use crate::config::Config;
use crate::consts::{
    ACT_DIM, INITIAL_RANDOM, N_LIDAR, OBS_DIM, SCALE, TERRAIN_STEP, VIEWPORT_W, WALKER_SEPARATION,
    start_x,
};
use crate::lidar::{self, Scan, Scene};
use crate::observe::{self, Reading};
use crate::physics::{self, ContactEvent, ContactLog, GroupFilter, Tag};
use crate::rng::NumpyRng;
use crate::rules::{self, Ending, Shaping, Situation};
use crate::terrain::Cloud;
use crate::walker::{Walker, wrap};
use crate::{package, startup, terrain};

/// An action that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActionError {
    #[error("expected {expected} action floats (4 per walker), got {got}")]
    Length { expected: usize, got: usize },
    /// The reference's clip wrapper rejects NaN; a clip cannot place it.
    #[error("action {index} (walker {walker}, joint {joint}) is NaN")]
    NaN {
        index: usize,
        walker: usize,
        joint: usize,
    },
}

/// A walker's four joints as (angle, speed) and its two contact flags.
pub type JointReadings = ([(f64, f64); 4], [bool; 2]);

/// How a step left the episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct StepStatus {
    /// The episode ended by its rules (a failure, the goal, every agent done)
    /// or, with `max_cycles_truncates` false, by the cap.
    pub terminated: bool,
    /// The cap ended it and `max_cycles_truncates` is set.
    pub truncated: bool,
    /// The package passed the goal.
    pub success: bool,
}

impl StepStatus {
    pub fn ended(self) -> bool {
        self.terminated || self.truncated
    }
}

pub struct Game {
    config: Config,
    /// The env RNG (`self.np_random`): seeded once, not at each reset, so
    /// the terrain and noise change from episode to episode.
    rng: NumpyRng,
    /// The reset push on every hull, `uniform(-5, 5)` from a fresh stream
    /// of the seed: the same for every walker and every episode.
    force: f64,
    world: PhysicsWorld,
    log: ContactLog,
    events: Vec<ContactEvent>,
    terrain_y: Vec<f64>,
    /// The terrain colliders' segments, for the lidar.
    terrain: Vec<Segment>,
    /// The backdrop's clouds (drawn only; see [`terrain::clouds`]).
    clouds: Vec<Cloud>,
    /// The reference's `self.scroll`: the viewport's left edge in metres,
    /// set by each scroll (reset and step).
    scroll_x: f64,
    /// Each walker's last lidar scan; a removed walker keeps its last one,
    /// as the reference's callbacks do.
    scans: Vec<Scan>,
    package: RigidBodyHandle,
    /// `None` once a walker's bodies were removed.
    walkers: Vec<Option<Walker>>,
    /// Hull angles unwrapped, as Box2D's (rapier's wrap at pi).
    hull_angles: Vec<f64>,
    fallen: Vec<bool>,
    game_over: bool,
    shaping: Shaping,
    /// Agents whose episode ended (they receive zeros from then on).
    agent_done: Vec<bool>,
    frames: u32,
    /// The reset force acts during the first step only.
    force_pending: bool,
    /// The reset pose is still to be made consistent (see [`Game::settle`]).
    settle_pending: bool,
}

impl Game {
    /// An environment on `seed`, already reset. `config` must be valid.
    pub fn new(config: &Config, seed: u64) -> Game {
        let n = config.n_walkers;
        let mut game = Game {
            config: config.clone(),
            rng: NumpyRng::new(seed),
            force: NumpyRng::new(seed).uniform(-INITIAL_RANDOM, INITIAL_RANDOM),
            world: physics::new_world(),
            log: ContactLog::default(),
            events: Vec::new(),
            terrain_y: Vec::new(),
            terrain: Vec::new(),
            clouds: Vec::new(),
            scroll_x: 0.0,
            scans: vec![
                Scan {
                    origin: (0.0, 0.0),
                    fractions: [1.0; N_LIDAR],
                };
                n
            ],
            package: RigidBodyHandle::invalid(),
            walkers: Vec::new(),
            hull_angles: vec![0.0; n],
            fallen: vec![false; n],
            game_over: false,
            shaping: Shaping::new(n),
            agent_done: vec![false; n],
            frames: 0,
            force_pending: false,
            settle_pending: false,
        };
        let mut scratch = vec![0.0; n * OBS_DIM];
        game.reset(&mut scratch);
        game
    }

    pub fn config(&self) -> &Config {
        &self.config
    }
    pub fn n_walkers(&self) -> usize {
        self.config.n_walkers
    }
    pub fn frames(&self) -> u32 {
        self.frames
    }
    pub fn terrain_y(&self) -> &[f64] {
        &self.terrain_y
    }
    /// Walkers flagged as fallen this episode.
    pub fn fallen(&self) -> &[bool] {
        &self.fallen
    }
    /// Agents whose episode is over (each fell, with `terminate_on_fall`
    /// false, or the episode ended); from then on they receive zeros.
    pub fn agent_done(&self) -> &[bool] {
        &self.agent_done
    }
    /// The package touched something other than a hull this episode.
    pub fn game_over(&self) -> bool {
        self.game_over
    }
    /// The package's x, y and angle.
    pub fn package_pose(&self) -> (f64, f64, f64) {
        let b = &self.world.bodies[self.package];
        let t = b.translation();
        (
            f64::from(t.x),
            f64::from(t.y),
            f64::from(b.rotation().angle()),
        )
    }
    /// How far the package moved along x from its start.
    pub fn package_travel(&self) -> f64 {
        let xs: Vec<f64> = (0..self.config.n_walkers).map(start_x).collect();
        self.package_pose().0 - package::start(&xs).0
    }
    /// Walker i's hull origin, if its bodies are still in the world.
    pub fn hull_position(&self, i: usize) -> Option<(f64, f64)> {
        let w = self.walkers.get(i)?.as_ref()?;
        let t = self.world.bodies[w.hull].translation();
        Some((f64::from(t.x), f64::from(t.y)))
    }
    /// Walker i's bodies `[hull, upper(-1), lower(-1), upper(+1), lower(+1)]`,
    /// each as `[x, y, angle, vx, vy, angular velocity]`; for traces.
    pub fn walker_bodies(&self, i: usize) -> Option<[[f64; 6]; 5]> {
        let w = self.walkers.get(i)?.as_ref()?;
        let read = |h: RigidBodyHandle| {
            let b = &self.world.bodies[h];
            let (t, v) = (b.translation(), b.linvel());
            [t.x, t.y, b.rotation().angle(), v.x, v.y, b.angvel()].map(f64::from)
        };
        Some(w.bodies().map(read))
    }
    /// Walker i's joints `[hip(-1), knee(-1), hip(+1), knee(+1)]` as (angle,
    /// speed), and its two contact flags.
    pub fn walker_joints(&self, i: usize) -> Option<JointReadings> {
        let w = self.walkers.get(i)?.as_ref()?;
        let joints =
            [0, 1, 2, 3].map(|k| (w.joint_angle(&self.world, k), w.joint_speed(&self.world, k)));
        Some((joints, w.ground_contact))
    }
    /// Puts every body in a given state (`[x, y, angle, vx, vy, angular
    /// velocity]`: each walker's five bodies in the order of
    /// [`Game::walker_bodies`], then the package), as if the episode had
    /// run there: the start-up projection and the reset push are skipped.
    /// For comparing the dynamics from a state of the reference.
    pub fn load_state(&mut self, states: &[[f64; 6]]) -> Result<(), String> {
        let mut handles = Vec::new();
        for w in &self.walkers {
            let w = w.as_ref().ok_or("a walker was removed")?;
            handles.extend(w.bodies());
        }
        handles.push(self.package);
        if states.len() != handles.len() {
            return Err(format!(
                "expected {} body states, got {}",
                handles.len(),
                states.len()
            ));
        }
        for (&h, s) in handles.iter().zip(states) {
            let body = &mut self.world.bodies[h];
            body.set_translation(Vector::new(s[0] as f32, s[1] as f32), true);
            body.set_rotation(Rotation::new(s[2] as f32), true);
            body.set_linvel(Vector::new(s[3] as f32, s[4] as f32), true);
            body.set_angvel(s[5] as f32, true);
            body.reset_forces(true);
        }
        for (w, angle) in self.walkers.iter().zip(&mut self.hull_angles) {
            if let Some(w) = w {
                *angle = f64::from(self.world.bodies[w.hull].rotation().angle());
            }
        }
        self.settle_pending = false;
        self.force_pending = false;
        Ok(())
    }
    /// The package's vertical velocity.
    pub fn package_vy(&self) -> f64 {
        f64::from(self.world.bodies[self.package].linvel().y)
    }
    /// The reset push on each hull (N, along x).
    pub fn reset_force(&self) -> f64 {
        self.force
    }

    /// The reference's `reset(seed=...)`: the env stream and the reset push
    /// start over from `seed`, then a new episode starts.
    pub fn reset_with_seed(&mut self, seed: u64, obs: &mut [f32]) {
        self.rng = NumpyRng::new(seed);
        self.force = NumpyRng::new(seed).uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        self.reset(obs);
    }

    /// Starts a new episode in a fresh world and writes its first
    /// observations (`n * 31` floats).
    pub fn reset(&mut self, obs: &mut [f32]) {
        let n = self.config.n_walkers;
        self.world = physics::new_world();
        self.log = ContactLog::default();
        let xs: Vec<f64> = (0..n).map(start_x).collect();
        // The reference's creation and draw order: package, terrain (and its
        // clouds' draws), then the walkers.
        self.package = package::build(
            &mut self.world,
            self.config.package_scale(),
            package::start(&xs),
        );
        self.terrain_y = terrain::heights(&mut self.rng, self.config.terrain_length);
        self.clouds = terrain::clouds(&mut self.rng, self.config.terrain_length);
        let colliders = terrain::build(&mut self.world, &self.terrain_y);
        self.terrain = colliders
            .iter()
            .filter_map(|&h| self.world.colliders.get(h)?.shape().as_segment().copied())
            .collect();
        self.walkers = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| Some(Walker::build(&mut self.world, i, x)))
            .collect();
        self.hull_angles.fill(0.0);
        self.fallen.fill(false);
        self.game_over = false;
        self.shaping = Shaping::new(n);
        self.agent_done.fill(false);
        self.frames = 0;
        // The reset's own scroll: observations and the reward baselines.
        self.scroll(obs);
        self.settle_pending = true;
    }

    /// Makes the reset pose consistent by position alone, before the first
    /// step moves anything.
    ///
    /// The reference's reset pose opens each hip by 0.53 m and bends each
    /// knee past its limit (reference 2.3). Box2D closes such errors in its
    /// position solver, which moves bodies without giving them velocity
    /// (`scripts/multiwalker_probe/startup.py`: after step 1 every walker
    /// body moves at the 0.2 m/s that gravity gave it, or rests on the
    /// ground). Rapier closes them in its velocity solver, and the push of
    /// the legs out of the ground stays as a launch. So [`startup::settle`]
    /// replays Box2D's first two position solves on every walker, and the
    /// first rapier step starts from there, without warm start, as a fresh
    /// Box2D world's does.
    fn settle(&mut self) {
        self.world.integration_parameters.warmstart_coefficient = 0.0;
        for w in self.walkers.iter().flatten() {
            startup::settle(&mut self.world, w, &self.terrain_y);
        }
        for (_, joint) in self.world.impulse_joints.iter_mut() {
            joint.impulses = Default::default();
        }
        for w in self.walkers.iter().flatten() {
            self.world.bodies[w.hull].add_force(Vector::new(self.force as f32, 0.0), true);
        }
        self.force_pending = true;
    }

    /// One parallel step: `actions` (`n * 4`, clipped to [-1, 1]) for every
    /// walker, one physics step, then observations (`n * 31`) and rewards
    /// (`n`). Agents already done get zeros and their actions are ignored.
    pub fn step(
        &mut self,
        actions: &[f32],
        obs: &mut [f32],
        rewards: &mut [f32],
    ) -> Result<StepStatus, ActionError> {
        let n = self.config.n_walkers;
        if actions.len() != n * ACT_DIM {
            return Err(ActionError::Length {
                expected: n * ACT_DIM,
                got: actions.len(),
            });
        }
        if let Some(index) = actions.iter().position(|a| a.is_nan()) {
            return Err(ActionError::NaN {
                index,
                walker: index / ACT_DIM,
                joint: index % ACT_DIM,
            });
        }
        if self.settle_pending {
            self.settle();
            self.settle_pending = false;
        }
        for (i, chunk) in actions.chunks_exact(ACT_DIM).enumerate() {
            if self.agent_done[i] {
                continue; // a dead agent's motors keep their last setting
            }
            if let Some(w) = &self.walkers[i] {
                let a = [chunk[0], chunk[1], chunk[2], chunk[3]].map(|v| v.clamp(-1.0, 1.0));
                w.apply_action(&mut self.world, &a);
            }
        }
        let moving = self.walkers.iter().flatten().flat_map(|w| w.bodies());
        physics::kick_gravity(&mut self.world, moving.chain([self.package]));
        self.world.step_with_events(&GroupFilter, &self.log);
        if self.force_pending {
            for w in self.walkers.iter().flatten() {
                self.world.bodies[w.hull].reset_forces(true);
            }
            self.force_pending = false;
            // A fresh Box2D world has no impulses to warm-start its first
            // step with; from the second on both warm-start.
            self.world.integration_parameters.warmstart_coefficient = 1.0;
        }
        self.track_hull_angles();
        self.apply_contacts();
        let outcome = self.scroll(obs);
        let mixed = rules::mix(&self.config, &outcome.raw);
        self.frames += 1;
        for i in 0..n {
            if self.agent_done[i] {
                rewards[i] = 0.0;
                obs[i * OBS_DIM..(i + 1) * OBS_DIM].fill(0.0);
            } else {
                rewards[i] = mixed[i] as f32;
            }
        }
        for (done, &now) in self.agent_done.iter_mut().zip(&outcome.done) {
            *done |= now;
        }
        let by_rules = outcome.ending.is_some() || self.agent_done.iter().all(|&d| d);
        let capped = self.frames >= self.config.max_cycles;
        let truncates = self.config.max_cycles_truncates;
        Ok(StepStatus {
            terminated: by_rules || (capped && !truncates),
            truncated: capped && truncates && !by_rules,
            success: outcome.ending == Some(Ending::Success),
        })
    }

    fn track_hull_angles(&mut self) {
        for (w, angle) in self.walkers.iter().zip(&mut self.hull_angles) {
            if let Some(w) = w {
                let now = f64::from(self.world.bodies[w.hull].rotation().angle());
                *angle += wrap(now - *angle);
            }
        }
    }

    /// The reference's contact listener on this step's begins and ends.
    fn apply_contacts(&mut self) {
        self.log.drain_into(&mut self.events);
        let live =
            |w: usize, walkers: &[Option<Walker>]| walkers.get(w).is_some_and(Option::is_some);
        for &(a, b, started) in &self.events {
            for (this, other) in [(a, b), (b, a)] {
                match this {
                    Some(Tag::Hull(w))
                        if started && other != Some(Tag::Package) && live(w, &self.walkers) =>
                    {
                        self.fallen[w] = true;
                    }
                    Some(Tag::Package) if started => {
                        let on_hull = matches!(other, Some(Tag::Hull(w)) if live(w, &self.walkers));
                        if !on_hull {
                            self.game_over = true;
                        }
                    }
                    Some(Tag::LowerLeg { walker, side }) => {
                        if let Some(Some(w)) = self.walkers.get_mut(walker) {
                            w.ground_contact[side] = started;
                        }
                    }
                    _ => {}
                }
            }
        }
    }

    /// `scroll_subroutine`: observations, the rules' outcome, and removal of
    /// the fallen (after their observations were taken).
    fn scroll(&mut self, obs: &mut [f32]) -> rules::Outcome {
        let n = self.config.n_walkers;
        self.observe(obs);
        self.scroll_x = self.reference_scroll();
        let angles: Vec<Option<f64>> = (0..n)
            .map(|i| self.walkers[i].as_ref().map(|_| self.hull_angles[i]))
            .collect();
        let (package_x, _, _) = self.package_pose();
        let situation = Situation {
            hull_angles: &angles,
            package_x,
            fallen: &self.fallen,
            game_over: self.game_over,
        };
        let outcome = rules::scroll(&self.config, &mut self.shaping, &situation);
        if self.config.remove_on_fall {
            for i in 0..n {
                if self.fallen[i]
                    && let Some(w) = self.walkers[i].take()
                {
                    w.destroy(&mut self.world);
                }
            }
        }
        outcome
    }

    /// `scroll_subroutine`'s `self.scroll`: the mean hull x, a removed
    /// walker counting as 0 (the reference's `xpos` stays zero for it),
    /// less a fifth of the viewport and the team's spread.
    fn reference_scroll(&self) -> f64 {
        let n = self.config.n_walkers;
        let sum: f64 = (0..n)
            .filter_map(|i| self.hull_position(i))
            .map(|(x, _)| x)
            .sum();
        sum / n as f64
            - VIEWPORT_W / SCALE / 5.0
            - (n as f64 - 1.0) * WALKER_SEPARATION * TERRAIN_STEP
    }

    /// Every walker's 31 entries into `obs`; zeros for a removed walker.
    pub(crate) fn observe(&mut self, obs: &mut [f32]) {
        let n = self.config.n_walkers;
        let hulls: Vec<Option<(f64, f64)>> = (0..n).map(|i| self.hull_position(i)).collect();
        let scene_walkers = lidar::walker_parts(
            &self.world,
            self.walkers
                .iter()
                .zip(&hulls)
                .enumerate()
                .filter_map(|(i, (w, h))| Some((i, (*h)?.0, w.as_ref()?.colliders))),
        );
        let package = self.package_pose();
        for i in 0..n {
            let out = &mut obs[i * OBS_DIM..(i + 1) * OBS_DIM];
            let (Some(w), Some(origin)) = (&self.walkers[i], hulls[i]) else {
                out.fill(0.0);
                continue;
            };
            let scene = Scene {
                terrain: &self.terrain,
                walkers: &scene_walkers,
            };
            let hull = &self.world.bodies[w.hull];
            let v = hull.linvel();
            let reading = Reading {
                angle: self.hull_angles[i],
                angular_velocity: f64::from(hull.angvel()),
                velocity: (f64::from(v.x), f64::from(v.y)),
                joint_angles: [0, 1, 2, 3].map(|k| w.joint_angle(&self.world, k)),
                joint_speeds: [0, 1, 2, 3].map(|k| w.joint_speed(&self.world, k)),
                contacts: w.ground_contact,
                lidar: lidar::scan(&scene, i, origin),
            };
            self.scans[i] = Scan {
                origin,
                fractions: reading.lidar,
            };
            let own = observe::own(&reading);
            let team = observe::team(&self.config, &mut self.rng, i, &hulls, package);
            observe::write(out, &own, &team);
        }
    }
}

mod view;

#[cfg(test)]
mod tests;
