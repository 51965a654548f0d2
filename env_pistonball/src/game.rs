//! One Pistonball environment on rapier2d, following `docs/spec/pistonball-reference.md`
//! section by section.
//!
//! World units are the reference's screen pixels, y pointing down (the pymunk world
//! uses the same coordinates), so every constant below is the reference's number and
//! the ball's angle has pymunk's sign. Gravity is (0, +750) px/s^2.
//!
//! One environment step ("cycle") is, for i = 0..n in order: teleport piston i by its
//! action, then advance the physics by 1/20 s (spec section 3). Rewards and the
//! termination test are evaluated once, after the last sub-step (section 5).
//!
//! # Why the ball moved faster than the reference's, and how it is made to match
//!
//! Three differences between rapier 0.36 and Chipmunk (pymunk 7.4) made a spinning
//! ball travel further and fail less than in PettingZoo (measured cycle by cycle from
//! identical start states, see `docs/fidelity-2026-12-15.md`):
//!
//! 1. **An angular-velocity cap.** Rapier clamps every body's angular velocity to
//!    pi/4 rad per step (15.71 rad/s at dt = 1/20) unless the body allows fast
//!    rotation; `random_rotate` draws up to 6 pi = 18.85 rad/s, so every spin above
//!    15.71 rad/s was silently cut to 15.71 on the first sub-step. Chipmunk has no
//!    cap. The ball is built with `allow_fast_rotation(true)`.
//! 2. **Contact anchors that ride the ball's rotation.** Rapier's solver runs a biased
//!    pass (position correction), integrates the poses, then an unbiased "relax" pass
//!    in which friction is solved. For that pass it re-measures each contact's
//!    separation from anchor points fixed in each body's frame. On a disc spinning by
//!    w dt = 0.3-0.9 rad per step, the ball's anchor has rotated up and away from the
//!    piston by r (1 - cos(w dt)) (up to 16 px), so the relax pass takes the contact
//!    for separated, lets the ball keep approaching at that gap / dt, and applies too
//!    small a normal impulse and with it the wrong friction. The faster the spin, the
//!    larger the error (none below about 7 rad/s): that is why the distance covered
//!    depended on the spin, while in Chipmunk a sliding ball's speed is set by kinetic
//!    friction alone. Here the relax pass is switched off
//!    (`num_internal_stabilization_iterations = 0`), so contacts are solved once,
//!    before the poses move, and friction is solved in that pass; the part of the
//!    resulting velocity that only pushed the ball out of a piston (rapier's bias,
//!    Chipmunk's separate `v_bias` that it discards after the position update) is then
//!    removed from the ball's velocity along each loaded contact normal
//!    (`strip_push_out_velocity`), so a rising piston still pushes without launching.
//!    Friction in that pass sees the push-out impulse as well as the real one;
//!    `PushOutFriction` scales each contact's friction coefficient by the real share
//!    so that the Coulomb limit is Chipmunk's `friction * jnAcc` (without the bias).
//! 3. **Integration order.** Chipmunk moves the bodies with the previous step's
//!    velocity (plus its bias) and then solves the new velocity; rapier solves first
//!    and then moves. Both give the same sequence, shifted: rapier's pose after step
//!    k is Chipmunk's pose after step k + 1. So the reference's ball position (what its
//!    reward, termination, observations and the heuristic read) is rapier's pose before
//!    the last sub-step, which `Game` keeps; velocities correspond directly. Before,
//!    the ball was reported one sub-step ahead (4-6 px at the speeds of a rolling ball).
//!
//! Chipmunk's collision slop (0.1 px of overlap its position correction leaves alone)
//! is reproduced by the same hook, which adds it to each contact's separation; rapier
//! itself corrects overlaps to zero, which left the ball 0.1 px higher than the
//! reference's (446.0 instead of 446.1 on a piston at 491).
//!
//! Rapier's continuous collision detection is turned off: Chipmunk has none, and its
//! motion clamp stopped a falling ball exactly on the piston instead of letting it
//! penetrate by the 3 px Chipmunk then removes by position correction.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rapier2d::prelude::*;

use crate::config::Config;
use crate::render::FrameView;

/// Width of a wall, a piston and the crop stride, in px.
pub const WALL_WIDTH: f32 = 40.0;
pub const PISTON_WIDTH: f32 = 40.0;
pub const PISTON_RADIUS: f32 = 5.0;
pub const BALL_RADIUS: f32 = 40.0;
pub const SCREEN_HEIGHT: f32 = 560.0;
/// Pixels a piston moves per unit of action, per cycle.
pub const PIXELS_PER_POSITION: f32 = 4.0;
/// Lowest piston body y: 560 - 40 - (40 - 11).
pub const PISTON_Y_MAX: f32 = 491.0;
/// Highest piston body y: 491 - 16 * 4 (16 intervals, 17 discrete levels).
pub const PISTON_Y_MIN: f32 = 427.0;
/// Physics sub-step: the reference's FPS is 20.
pub const DT: f32 = 1.0 / 20.0;
pub const GRAVITY: f32 = 750.0;
/// Friction of walls and pistons (their elasticity is 0).
pub const STATIC_FRICTION: f32 = 0.64;
/// Chipmunk's `collision_slop`: the overlap its position correction leaves alone.
pub const COLLISION_SLOP: f32 = 0.1;
/// Radius of the wall segments (their inner faces are 1 px inside the 40-px line).
pub const WALL_RADIUS: f32 = 1.0;

/// Rapier parameters chosen to reproduce Chipmunk's contact behaviour in pixel units.
mod solver {
    /// Rapier's tolerances are relative to `length_unit`; the typical object size
    /// here is 40 px (piston width, ball radius).
    pub const LENGTH_UNIT: f32 = 40.0;
    /// Rapier's geometric slop (not a correction deadzone: Chipmunk's slop is added
    /// by the contact hook, see `COLLISION_SLOP`), set to the same 0.1 px.
    pub const NORMALIZED_ALLOWED_LINEAR_ERROR: f32 = 0.1 / LENGTH_UNIT;
    /// Chipmunk removes (1 - 0.0001^dt) = 36.9% of the penetration beyond the slop per
    /// 1/20-s step through its bias velocity, which it discards afterwards (no launch),
    /// while its velocity constraint stays rigid. Rapier's soft contacts do the same with
    /// a bias velocity (removed afterwards by `strip_push_out_velocity`, since the relax
    /// pass that would remove it is off, module docs); their error reduction per
    /// step is erp = dt w / (dt w + 2 zeta) (w = 2 pi f, a spring of natural frequency f
    /// and damping ratio zeta), and the velocity constraint is softened by a CFM term
    /// that vanishes as zeta grows. So: zeta = 10 (rapier's default, CFM ~0.3%, a
    /// near-rigid contact as in Chipmunk) and f chosen to give erp = 0.369:
    /// dt w = 2 zeta erp / (1 - erp), f = 37.2 Hz. `tests/physics.rs` checks the decay.
    pub const CHIPMUNK_ERP: f32 = 0.369;
    pub const CONTACT_DAMPING_RATIO: f32 = 10.0;
    pub const CONTACT_NATURAL_FREQUENCY: f32 = 2.0 * CONTACT_DAMPING_RATIO * CHIPMUNK_ERP
        / (1.0 - CHIPMUNK_ERP)
        / (2.0 * std::f32::consts::PI * super::DT);
    /// Rapier caps the corrective velocity (normalised 3.0 = 120 px/s = 6 px per step by
    /// default); Chipmunk has no cap, and a 4-px push needs at most ~1.5 px per step,
    /// so the cap is raised out of the way.
    pub const NORMALIZED_MAX_CORRECTIVE_VELOCITY: f32 = 1000.0;
    /// One sub-step per physics step, so the erp above is per 1/20-s step as in
    /// Chipmunk (rapier's "solver iterations" are sub-steps; the erp would compound
    /// over them).
    pub const NUM_SOLVER_ITERATIONS: usize = 1;
    /// Chipmunk's 10 Gauss-Seidel sweeps within the step. They matter where the ball
    /// touches two pistons at once (a V notch): with one sweep the first contact
    /// solved took the whole landing impulse (1.1 units on the neighbour's rounded end
    /// against Chipmunk's 77). Replaying 250 reference episodes, one sweep gave a
    /// median |x error| of 0.52 / 10.9 px after 1 / 5 cycles and an open-loop mean
    /// length of 18.6 cycles (reference 36.8), ten sweeps 0.29 / 5.5 px and 33.5; the
    /// cost is about 8% of the step.
    pub const NUM_INTERNAL_PGS_ITERATIONS: usize = 10;
    /// No relax pass: see the module docs (cause 2).
    pub const NUM_INTERNAL_STABILIZATION_ITERATIONS: usize = 0;
    /// No CCD: Chipmunk has none (module docs).
    pub const MAX_CCD_SUBSTEPS: usize = 0;
}

/// Piston i's body x (its left end; the capsule covers [40 + 40 i, 80 + 40 i]).
pub fn piston_body_x(i: usize) -> f32 {
    45.0 + PISTON_WIDTH * i as f32
}

/// Piston i's centre x: 60 + 40 i.
pub fn piston_centre_x(i: usize) -> f32 {
    60.0 + PISTON_WIDTH * i as f32
}

/// Screen width 2 * 40 + 40 n.
pub fn screen_width(n_pistons: usize) -> f32 {
    2.0 * WALL_WIDTH + PISTON_WIDTH * n_pistons as f32
}

/// The ball's start position without random drop: (max(81, W - 110), 410).
pub fn ball_start(n_pistons: usize) -> (f32, f32) {
    ((screen_width(n_pistons) - 110.0).max(81.0), 410.0)
}

/// The reference's `ballpos()`: the ball's left edge, truncated to an integer and
/// clipped to the wall line at 40.
pub fn ball_pos(ball_x: f32) -> i32 {
    ((ball_x - BALL_RADIUS).trunc() as i32).max(40)
}

/// The v6 termination test: a first-order look-ahead of one physics step (dt = 1/20,
/// not the cycle) on the truncated, clipped integer position, with 1 px of slack.
pub fn look_ahead_terminates(ball_pos: i32, ball_vx: f32) -> bool {
    ball_pos as f32 + ball_vx * DT <= 41.0
}

/// What one cycle produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    pub terminated: bool,
    pub truncated: bool,
}

/// One environment. Its RNG stream (PCG64 seeded from `seed`) draws every reset, so
/// the k-th episode of a game depends only on the config, the seed and k.
pub struct Game {
    config: Config,
    rng: Pcg64,
    world: PhysicsWorld,
    ball: RigidBodyHandle,
    ball_collider: ColliderHandle,
    /// The ball's pose as the reference reports it: rapier's pose before the last
    /// physics step (module docs, cause 3).
    shown: BallPose,
    /// The ball's angle after the last physics step, accumulated as Chipmunk does.
    angle: f32,
    /// One parentless (static) collider per piston, see `build_world`.
    pistons: Vec<ColliderHandle>,
    piston_y: Vec<f32>,
    frames: u32,
    p_prev: i32,
    /// D0 = p0 - 40, the distance the ball's left edge must travel.
    distance: f64,
    episode: u64,
}

impl Game {
    /// Builds the game and draws its first episode. `config` must be valid.
    pub fn new(config: &Config, seed: u64) -> Game {
        let mut game = Game {
            config: config.clone(),
            rng: Pcg64::seed_from_u64(seed),
            world: PhysicsWorld::new(),
            ball: RigidBodyHandle::invalid(),
            ball_collider: ColliderHandle::invalid(),
            shown: BallPose {
                x: 0.0,
                y: 0.0,
                angle: 0.0,
            },
            angle: 0.0,
            pistons: Vec::with_capacity(config.n_pistons),
            piston_y: vec![PISTON_Y_MAX; config.n_pistons],
            frames: 0,
            p_prev: 0,
            distance: 1.0,
            episode: 0,
        };
        game.start_episode();
        game.episode = 0;
        game
    }

    /// Starts the next episode of this game's stream (spec section 4).
    pub fn reset(&mut self) {
        self.start_episode();
    }

    fn start_episode(&mut self) {
        let n = self.config.n_pistons;
        // Draw order as the reference: piston offsets left to right, then v, h, then
        // two angular velocities of which the second is used.
        for y in self.piston_y.iter_mut() {
            let d = 4 * self.rng.random_range(0..8u32);
            *y = PISTON_Y_MAX - d as f32;
        }
        let (mut v, mut h) = (0i32, 0i32);
        if self.config.random_drop {
            v = self.rng.random_range(-15..=15);
            h = self.rng.random_range(-30..=30);
        }
        let mut angvel = 0.0f32;
        if self.config.random_rotate {
            let bound = 6.0 * std::f64::consts::PI;
            let _overwritten: f64 = self.rng.random_range(-bound..bound);
            angvel = self.rng.random_range(-bound..bound) as f32;
        }
        let ball_x = (screen_width(n) - 110.0 + h as f32).max(81.0);
        let ball_y = 410.0 + v as f32;
        self.build_world(ball_x, ball_y, angvel);
        self.frames = 0;
        self.p_prev = ball_pos(ball_x);
        self.distance = f64::from(self.p_prev - 40);
        self.episode += 1;
    }

    /// A fresh world for each episode, as the reference builds a new `Space` on reset.
    fn build_world(&mut self, ball_x: f32, ball_y: f32, angvel: f32) {
        let n = self.config.n_pistons;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, GRAVITY);
        let p = &mut world.integration_parameters;
        p.dt = DT;
        p.length_unit = solver::LENGTH_UNIT;
        p.normalized_allowed_linear_error = solver::NORMALIZED_ALLOWED_LINEAR_ERROR;
        p.normalized_max_corrective_velocity = solver::NORMALIZED_MAX_CORRECTIVE_VELOCITY;
        p.num_solver_iterations = solver::NUM_SOLVER_ITERATIONS;
        p.num_internal_pgs_iterations = solver::NUM_INTERNAL_PGS_ITERATIONS;
        p.num_internal_stabilization_iterations = solver::NUM_INTERNAL_STABILIZATION_ITERATIONS;
        p.max_ccd_substeps = solver::MAX_CCD_SUBSTEPS;
        // Walls and pistons both have zero velocity in the reference, so the same
        // softness applies whether rapier treats the other side as fixed or not.
        let softness = SpringCoefficients::new(
            solver::CONTACT_NATURAL_FREQUENCY,
            solver::CONTACT_DAMPING_RATIO,
        );
        p.contact_softness = softness;
        p.static_contact_softness = softness;

        // Friction and restitution combine by product, as Chipmunk's do.
        let static_shape = |c: ColliderBuilder| {
            c.friction(STATIC_FRICTION)
                .restitution(0.0)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution_combine_rule(CoefficientCombineRule::Multiply)
        };

        let w = screen_width(n);
        let (l, r, t, b) = (40.0, w - 40.0, 40.0, 520.0);
        for (a, z) in [
            ((l, t), (r, t)),
            ((l, t), (l, b)),
            ((l, b), (r, b)),
            ((r, t), (r, b)),
        ] {
            let shape = ColliderBuilder::capsule_from_endpoints(
                Vector::new(a.0, a.1),
                Vector::new(z.0, z.1),
                WALL_RADIUS,
            );
            world.insert_collider(static_shape(shape), None);
        }

        self.pistons.clear();
        for i in 0..n {
            // The reference's pistons are kinematic bodies that are only ever
            // teleported, so they always have zero velocity. Here each piston is a
            // parentless (static) collider moved by `Collider::set_translation`: the
            // same teleport with zero velocity by construction, and cheaper than 20
            // kinematic bodies, which rapier would integrate and refit every sub-step.
            // A segment (0,0)-(30,0) of radius 5 at the body position: a capsule.
            let shape = ColliderBuilder::capsule_from_endpoints(
                Vector::new(0.0, 0.0),
                Vector::new(30.0, 0.0),
                PISTON_RADIUS,
            )
            .translation(Vector::new(piston_body_x(i), self.piston_y[i]));
            let handle = world.insert_collider(static_shape(shape), None);
            self.pistons.push(handle);
        }

        // Mass 0.75 and a uniform disc's moment m r^2 / 2, as pymunk's
        // moment_for_circle(m, 0, 40). Pymunk never sleeps, so neither does the ball, and
        // it has no angular-velocity cap (module docs, cause 1).
        let ball_body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(ball_x, ball_y))
            .angvel(angvel)
            .can_sleep(false)
            .allow_fast_rotation(true);
        let ball_shape = ColliderBuilder::ball(BALL_RADIUS)
            .mass(self.config.ball_mass)
            .friction(self.config.ball_friction)
            .restitution(self.config.ball_elasticity)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .restitution_combine_rule(CoefficientCombineRule::Multiply)
            .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS);
        let (ball, ball_collider) = world.insert(ball_body, ball_shape);
        self.ball = ball;
        self.ball_collider = ball_collider;
        self.world = world;
        self.shown = BallPose {
            x: ball_x,
            y: ball_y,
            angle: 0.0,
        };
        self.angle = 0.0;
    }

    /// One physics step of 1/20 s, keeping the pose the reference would show (module
    /// docs, cause 3) and removing the push-out velocity (cause 2).
    fn physics_substep(&mut self) {
        let (x, y) = self.raw_ball_position();
        self.shown = BallPose {
            x,
            y,
            angle: self.angle,
        };
        let hooks = PushOutFriction {
            ball: self.ball,
            gravity_dt: GRAVITY * DT,
            erp_inv_dt: solver::CHIPMUNK_ERP / DT,
        };
        self.world.step_with_events(&hooks, &());
        // The angle as Chipmunk integrates it, w dt per step (rapier's own pose turns by
        // atan(w dt), a linearised rotation; only the angle shown depends on it).
        self.angle += self.world.bodies[self.ball].angvel() * DT;
        self.strip_push_out_velocity();
    }

    /// Chipmunk solves position correction as a separate bias velocity that moves the
    /// ball and is then discarded; with rapier's relax pass off, that push-out stays in
    /// the ball's velocity. A ball resting on or pushed by a piston has zero real
    /// velocity along the contact normal (restitution is 0), so any separating
    /// velocity along the normal of a contact that carried load is push-out: remove it.
    fn strip_push_out_velocity(&mut self) {
        let mut v = self.world.bodies[self.ball].linvel();
        let mut changed = false;
        for pair in self
            .world
            .narrow_phase
            .contact_pairs_with(self.ball_collider)
        {
            let PairContacts::Rigid(contacts) = &pair.contacts else {
                continue;
            };
            for manifold in &contacts.manifolds {
                let load: f32 = manifold.points.iter().map(|p| p.data.impulse).sum();
                if load <= 0.0 {
                    continue;
                }
                // The normal points from collider 1 to collider 2; orient it away from
                // the surface, into the ball.
                let n = if pair.collider2 == self.ball_collider {
                    manifold.data.normal
                } else {
                    -manifold.data.normal
                };
                let vn = v.dot(n);
                if vn > 0.0 {
                    v -= n * vn;
                    changed = true;
                }
            }
        }
        if changed {
            self.world.bodies[self.ball].set_linvel(v, true);
        }
    }

    /// The piston velocity (in units of 4 px, positive = up) for an action.
    /// Discrete: 0 = down, 1 = hold, 2 = up (rounded and clamped; NaN holds).
    /// Continuous: clipped to [-1, 1] (NaN holds), as the reference's ClipOutOfBounds.
    pub fn action_velocity(&self, action: f32) -> f32 {
        if action.is_nan() {
            return 0.0;
        }
        if self.config.continuous {
            action.clamp(-1.0, 1.0)
        } else {
            action.round().clamp(0.0, 2.0) - 1.0
        }
    }

    /// One cycle. `actions` has one value per piston; `rewards` receives each agent's
    /// reward. Does not reset: the caller resets after `terminated || truncated`.
    pub fn step(&mut self, actions: &[f32], rewards: &mut [f32]) -> StepOutcome {
        let n = self.config.n_pistons;
        assert_eq!(actions.len(), n, "one action per piston");
        assert_eq!(rewards.len(), n, "one reward per piston");
        for (i, &action) in actions.iter().enumerate() {
            // Teleport piston i (zero velocity), then one physics step, so piston i
            // has moved before sub-step i and pistons i+1.. have not yet.
            let v = self.action_velocity(action);
            let y = (self.piston_y[i] - v * PIXELS_PER_POSITION).clamp(PISTON_Y_MIN, PISTON_Y_MAX);
            if y != self.piston_y[i] {
                self.piston_y[i] = y;
                if let Some(piston) = self.world.colliders.get_mut(self.pistons[i]) {
                    piston.set_translation(Vector::new(piston_body_x(i), y));
                }
            }
            self.physics_substep();
        }
        self.finish_cycle(rewards)
    }

    /// Reward, termination and truncation after the last sub-step (spec sections 5, 6).
    fn finish_cycle(&mut self, rewards: &mut [f32]) -> StepOutcome {
        let (ball_x, _) = self.ball_position();
        let (vx, _) = self.ball_velocity();
        let p = ball_pos(ball_x);
        let terminated = look_ahead_terminates(p, vx);
        let mut global = -f64::from(p - self.p_prev) * (100.0 / self.distance);
        if !terminated {
            global += f64::from(self.config.time_penalty);
        }
        let local_ratio = f64::from(self.config.local_ratio);
        if local_ratio == 0.0 {
            rewards.fill(global as f32);
        } else {
            // The pre-1.12 local term: 0.5 (p_prev - p) raw px for the piston whose body
            // x is closest to the ball's left edge and its neighbours.
            let local = 0.5 * f64::from(self.p_prev - p);
            let near = self.nearest_piston(p);
            for (i, r) in rewards.iter_mut().enumerate() {
                let is_near = i.abs_diff(near) <= 1;
                let l = if is_near { local_ratio * local } else { 0.0 };
                *r = ((1.0 - local_ratio) * global + l) as f32;
            }
        }
        self.p_prev = p;
        self.frames += 1;
        let truncated = self.frames >= self.config.max_cycles;
        StepOutcome {
            terminated,
            truncated,
        }
    }

    /// Index of the piston whose body x is closest to `ball_left` (first on ties).
    fn nearest_piston(&self, ball_left: i32) -> usize {
        let mut best = 0;
        let mut best_d = f32::INFINITY;
        for i in 0..self.config.n_pistons {
            let d = (piston_body_x(i) - ball_left as f32).abs();
            if d < best_d {
                best = i;
                best_d = d;
            }
        }
        best
    }

    pub fn config(&self) -> &Config {
        &self.config
    }
    pub fn n_pistons(&self) -> usize {
        self.config.n_pistons
    }
    /// Cycles completed in this episode.
    pub fn frames(&self) -> u32 {
        self.frames
    }
    /// Episodes started so far (1 after `new`).
    pub fn episode(&self) -> u64 {
        self.episode
    }
    /// The reference's `ballpos()` now.
    pub fn ball_pos(&self) -> i32 {
        ball_pos(self.ball_position().0)
    }
    /// D0, the distance of the ball's start from the wall.
    pub fn distance(&self) -> f64 {
        self.distance
    }

    fn ball_body(&self) -> &RigidBody {
        &self.world.bodies[self.ball]
    }
    fn raw_ball_position(&self) -> (f32, f32) {
        let t = self.ball_body().translation();
        (t.x, t.y)
    }
    /// Ball centre in px, as the reference reports it after the same sub-steps.
    pub fn ball_position(&self) -> (f32, f32) {
        (self.shown.x, self.shown.y)
    }
    /// Ball velocity in px/s.
    pub fn ball_velocity(&self) -> (f32, f32) {
        let v = self.ball_body().linvel();
        (v.x, v.y)
    }
    /// Ball angular velocity in rad/s (pymunk's sign: y is down).
    pub fn ball_angvel(&self) -> f32 {
        self.ball_body().angvel()
    }
    /// Ball angle in radians, accumulated since the start (as pymunk's `angle`).
    pub fn ball_angle(&self) -> f32 {
        self.shown.angle
    }
    /// The ball's state in the reference's units and signs: centre (px, y down),
    /// velocity (px/s), angle (rad, accumulated) and angular velocity (rad/s).
    pub fn ball_state(&self) -> BallState {
        let (vx, vy) = self.ball_velocity();
        BallState {
            x: self.shown.x,
            y: self.shown.y,
            vx,
            vy,
            angle: self.shown.angle,
            angvel: self.ball_angvel(),
        }
    }
    /// Each piston's body y in px (its top surface is y - 5).
    pub fn piston_y(&self) -> &[f32] {
        &self.piston_y
    }

    /// Test and tooling hook: puts the ball at (x, y) with the given velocities, in the
    /// reference's convention: the next sub-step moves it by (vx, vy) dt first.
    pub fn set_ball_state(&mut self, x: f32, y: f32, vx: f32, vy: f32, angvel: f32) {
        if let Some(body) = self.world.bodies.get_mut(self.ball) {
            body.set_translation(Vector::new(x + vx * DT, y + vy * DT), true);
            body.set_linvel(Vector::new(vx, vy), true);
            body.set_angvel(angvel, true);
        }
        self.shown.x = x;
        self.shown.y = y;
    }

    /// Starts an episode in a given state instead of a drawn one, as the reference
    /// does after `reset()` followed by setting its bodies: pistons at `piston_y`, the
    /// ball at rest at (`ball_x`, `ball_y`) with angle 0 and `ball_angvel`. A fresh
    /// world, the cycle counter at 0, the reward's start distance from this ball. The
    /// game's RNG stream is not used, so the next `reset()` draws the episode it would
    /// have drawn anyway.
    pub fn reset_to(&mut self, start: &StartState) -> Result<(), StartStateError> {
        start.check(self.config.n_pistons)?;
        self.piston_y.copy_from_slice(&start.piston_y);
        self.build_world(start.ball_x, start.ball_y, start.ball_angvel);
        self.frames = 0;
        self.p_prev = ball_pos(start.ball_x);
        self.distance = f64::from(self.p_prev - 40);
        self.episode += 1;
        Ok(())
    }

    /// Test and tooling hook: teleports piston i to `y` (clamped to the range).
    pub fn set_piston_y(&mut self, i: usize, y: f32) {
        let y = y.clamp(PISTON_Y_MIN, PISTON_Y_MAX);
        self.piston_y[i] = y;
        if let Some(piston) = self.world.colliders.get_mut(self.pistons[i]) {
            piston.set_translation(Vector::new(piston_body_x(i), y));
        }
    }

    /// One physics sub-step with no piston move (for tests of the contact model).
    pub fn physics_step(&mut self) {
        self.physics_substep();
    }

    /// What the renderer draws.
    pub fn frame_view(&self) -> FrameView<'_> {
        let (ball_x, ball_y) = self.ball_position();
        FrameView {
            n_pistons: self.config.n_pistons,
            ball_x,
            ball_y,
            ball_angle: self.ball_angle(),
            piston_y: &self.piston_y,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct BallPose {
    x: f32,
    y: f32,
    angle: f32,
}

/// The ball's state in the reference's units (see `Game::ball_state`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallState {
    pub x: f32,
    pub y: f32,
    pub vx: f32,
    pub vy: f32,
    pub angle: f32,
    pub angvel: f32,
}

impl BallState {
    /// `[x, y, vx, vy, angle, angvel]`, the order of the reference traces.
    pub fn to_array(self) -> [f32; 6] {
        [self.x, self.y, self.vx, self.vy, self.angle, self.angvel]
    }
}

/// A start state for `Game::reset_to`: every piston's body y and the ball's centre
/// and angular velocity (the ball starts at rest with angle 0).
#[derive(Clone, Debug, PartialEq)]
pub struct StartState {
    pub piston_y: Vec<f32>,
    pub ball_x: f32,
    pub ball_y: f32,
    pub ball_angvel: f32,
}

/// A start state that does not fit the game.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartStateError {
    #[error("`piston_y` has {got} values but the game has {want} pistons")]
    PistonCount { got: usize, want: usize },
    #[error("`piston_y[{index}]` = {value} is outside the piston range [427, 491]")]
    PistonOutOfRange { index: usize, value: f32 },
    #[error("`{field}` = {value} is not a finite number")]
    NotFinite { field: &'static str, value: f32 },
    #[error(
        "`{field}` = {value} puts the ball outside the play area (x in [41, W - 41], y in [41, 519])"
    )]
    BallOutside { field: &'static str, value: f32 },
}

impl StartState {
    /// The state a game is in right after its reset.
    pub fn of(game: &Game) -> StartState {
        let (ball_x, ball_y) = game.ball_position();
        StartState {
            piston_y: game.piston_y().to_vec(),
            ball_x,
            ball_y,
            ball_angvel: game.ball_angvel(),
        }
    }

    /// Checks the state against a game of `n_pistons` pistons.
    pub fn check(&self, n_pistons: usize) -> Result<(), StartStateError> {
        if self.piston_y.len() != n_pistons {
            return Err(StartStateError::PistonCount {
                got: self.piston_y.len(),
                want: n_pistons,
            });
        }
        for (index, &value) in self.piston_y.iter().enumerate() {
            if !(PISTON_Y_MIN..=PISTON_Y_MAX).contains(&value) {
                return Err(StartStateError::PistonOutOfRange { index, value });
            }
        }
        for (field, value) in [
            ("ball_x", self.ball_x),
            ("ball_y", self.ball_y),
            ("ball_angvel", self.ball_angvel),
        ] {
            if !value.is_finite() {
                return Err(StartStateError::NotFinite { field, value });
            }
        }
        let w = screen_width(n_pistons);
        if !(41.0..=w - 41.0).contains(&self.ball_x) {
            return Err(StartStateError::BallOutside {
                field: "ball_x",
                value: self.ball_x,
            });
        }
        if !(41.0..=519.0).contains(&self.ball_y) {
            return Err(StartStateError::BallOutside {
                field: "ball_y",
                value: self.ball_y,
            });
        }
        Ok(())
    }
}

/// Contact hook for the ball. It adds Chipmunk's slop to each contact's separation
/// (module docs). And with friction solved in the biased pass (module docs, cause 2), its Coulomb limit would be `mu * (real + push-out impulse)`; Chipmunk
/// limits friction by the real normal impulse alone. Each contact's friction
/// coefficient is scaled by the real share, estimated before the solve from the
/// ball's approach speed after gravity (the real impulse) and the position
/// correction it will get (erp * penetration / dt, the push-out impulse).
struct PushOutFriction {
    ball: RigidBodyHandle,
    gravity_dt: f32,
    erp_inv_dt: f32,
}

impl PhysicsHooks for PushOutFriction {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let ball_is_1 = context.rigid_body1 == Some(self.ball);
        let Some(body) = context.bodies.get(self.ball) else {
            return;
        };
        let ModifiableContacts::Rigid(manifold) = &mut context.contacts else {
            return;
        };
        // Into the ball, away from the surface.
        let n = if ball_is_1 {
            -*manifold.normal
        } else {
            *manifold.normal
        };
        let v = body.linvel() + Vector::new(0.0, self.gravity_dt);
        let approach = (-v.dot(n)).max(0.0);
        // Chipmunk's slop: the first 0.1 px of overlap is not corrected.
        for c in manifold.solver_contacts.iter_mut() {
            c.dist += COLLISION_SLOP;
        }
        let depth = manifold
            .solver_contacts
            .iter()
            .map(|c| -c.dist)
            .fold(0.0f32, f32::max);
        let push = depth * self.erp_inv_dt;
        if push > 0.0 {
            *manifold.friction *= approach / (approach + push);
        }
    }
}
