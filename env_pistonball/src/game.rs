//! One Pistonball environment, following `docs/spec/pistonball-reference.md` section by
//! section.
//!
//! World units are the reference's screen pixels, y pointing down (the pymunk world
//! uses the same coordinates), so every constant below is the reference's number and
//! the ball's angle has pymunk's sign. Gravity is (0, +750) px/s^2.
//!
//! One environment step ("cycle") is, for i = 0..n in order: teleport piston i by its
//! action, then advance the physics by 1/20 s (spec section 3). Rewards and the
//! termination test are evaluated once, after the last sub-step (section 5).
//!
//! # The physics: Chipmunk's step, not a general engine's
//!
//! The ball is the only dynamic body; walls are static and the pistons are kinematic
//! bodies that are only teleported, so their velocity is always 0. The physics is
//! `crate::ball_space`, a copy of Chipmunk's (pymunk 7.4's) step restricted to that
//! case: positions first with the bias velocity, circle-segment contacts, arbiters
//! that keep their impulses across steps, bias and slop, gravity, warm start and 10
//! sequential-impulse sweeps, all in doubles.
//!
//! Why Chipmunk's own step rather than a general engine: at the V notch between two
//! pistons the ball touches two shapes at once, and the reference's result there is
//! not a converged solution. Chipmunk visits the contacts one after the other, 10
//! times, starting from last step's impulses, and the contact it visits first takes
//! almost the whole impact (a ball landing on a flat top beside a neighbour's rounded
//! end: 196.9 units on the flat top, 0 on the end). A solver that converges shares the
//! impact differently, even one configured to look like Chipmunk: a ball landing next
//! to a notch then leaves the reference's path within one cycle, and a slow ball that
//! the reference traps in a notch rolls on. With Chipmunk's contact model and sweep
//! order (the order is approximated, `ball_space` docs), replayed reference episodes
//! follow the reference inside its own chaos floor (`tests/replay.rs`). The figures,
//! and the general-engine (rapier2d) port this replaced, are in `docs/measurements/`
//! (Pistonball fidelity).
//!
//! What `Game` reports is Chipmunk's state after each step: the position was moved by
//! the previous step's velocity (plus bias) before this step's velocity was solved,
//! and the angle accumulates (w + w_bias) dt without wrapping, as pymunk's does.

use crate::ball_space::{BallBody, BallSpace, Segment, SpaceParams};
use crate::config::Config;
use crate::render::FrameView;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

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
/// Friction of walls and pistons.
pub const STATIC_FRICTION: f32 = 0.64;
/// Elasticity of walls and pistons.
pub const STATIC_ELASTICITY: f32 = 0.0;
/// Chipmunk's `collision_slop`: the overlap its position correction leaves alone.
pub const COLLISION_SLOP: f32 = 0.1;
/// Radius of the wall segments (their inner faces are 1 px inside the 40-px line).
pub const WALL_RADIUS: f32 = 1.0;

/// Chipmunk's solver iterations, collision bias and collision persistence as
/// pistonball's space has them (pymunk 7.4).
pub const SOLVER_ITERATIONS: usize = 10;
pub const COLLISION_BIAS: f64 = 0.0001;
pub const COLLISION_PERSISTENCE: u64 = 3;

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
    /// The ball, the walls (shapes 0..4) and the pistons (shapes 4..4 + n).
    space: BallSpace,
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
            space: BallSpace::new(
                space_params(config),
                BallBody::at_rest(0.0, 0.0, 0.0),
                vec![],
            ),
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

    /// A fresh space for each episode, as the reference builds a new `Space` on reset.
    fn build_world(&mut self, ball_x: f32, ball_y: f32, angvel: f32) {
        let n = self.config.n_pistons;
        let w = f64::from(screen_width(n));
        let (l, r, t, b) = (40.0, w - 40.0, 40.0, 520.0);
        // The order pistonball adds them: top, left, bottom, right.
        let mut shapes: Vec<Segment> = [
            ([l, t], [r, t]),
            ([l, t], [l, b]),
            ([l, b], [r, b]),
            ([r, t], [r, b]),
        ]
        .into_iter()
        .map(|(a, b)| Segment {
            body: [0.0, 0.0],
            a,
            b,
            radius: f64::from(WALL_RADIUS),
        })
        .collect();
        // Each piston: a kinematic body at (45 + 40 i, y) with a segment (0,0)-(30,0) of
        // radius 5, only ever teleported, so its velocity is always 0.
        shapes.extend((0..n).map(|i| Segment {
            body: piston_body(i, self.piston_y[i]),
            a: [0.0, 0.0],
            b: [f64::from(PISTON_WIDTH - 2.0 * PISTON_RADIUS), 0.0],
            radius: f64::from(PISTON_RADIUS),
        }));
        let ball = BallBody::at_rest(f64::from(ball_x), f64::from(ball_y), f64::from(angvel));
        self.space = BallSpace::new(space_params(&self.config), ball, shapes);
    }

    /// One physics step of 1/20 s.
    fn physics_substep(&mut self) {
        self.space.step(f64::from(DT));
    }

    /// Teleports piston i to `y` (its velocity stays 0).
    fn move_piston(&mut self, i: usize, y: f32) {
        self.piston_y[i] = y;
        self.space.set_shape_body(WALL_COUNT + i, piston_body(i, y));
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
                self.move_piston(i, y);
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

    /// Ball centre in px, as the reference reports it after the same steps.
    pub fn ball_position(&self) -> (f32, f32) {
        let p = self.space.ball.p;
        (p[0] as f32, p[1] as f32)
    }
    /// Ball velocity in px/s.
    pub fn ball_velocity(&self) -> (f32, f32) {
        let v = self.space.ball.v;
        (v[0] as f32, v[1] as f32)
    }
    /// Ball angular velocity in rad/s (pymunk's sign: y is down).
    pub fn ball_angvel(&self) -> f32 {
        self.space.ball.w as f32
    }
    /// Ball angle in radians, accumulated since the start (as pymunk's `angle`).
    pub fn ball_angle(&self) -> f32 {
        self.space.ball.a as f32
    }
    /// The ball's state in the reference's units and signs: centre (px, y down),
    /// velocity (px/s), angle (rad, accumulated) and angular velocity (rad/s).
    pub fn ball_state(&self) -> BallState {
        let (x, y) = self.ball_position();
        let (vx, vy) = self.ball_velocity();
        BallState {
            x,
            y,
            vx,
            vy,
            angle: self.ball_angle(),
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
        let ball = &mut self.space.ball;
        ball.p = [f64::from(x), f64::from(y)];
        ball.v = [f64::from(vx), f64::from(vy)];
        ball.v_bias = [0.0, 0.0];
        ball.w = f64::from(angvel);
        ball.w_bias = 0.0;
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
        self.move_piston(i, y.clamp(PISTON_Y_MIN, PISTON_Y_MAX));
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

/// The walls are shapes 0..4 of the space, the pistons follow.
const WALL_COUNT: usize = 4;

/// Piston i's body position for height y.
fn piston_body(i: usize, y: f32) -> [f64; 2] {
    [f64::from(piston_body_x(i)), f64::from(y)]
}

/// The space pistonball builds (spec section 3), with the config's ball.
fn space_params(config: &Config) -> SpaceParams {
    let mass = f64::from(config.ball_mass);
    let radius = f64::from(BALL_RADIUS);
    SpaceParams {
        gravity: [0.0, f64::from(GRAVITY)],
        iterations: SOLVER_ITERATIONS,
        slop: f64::from(COLLISION_SLOP),
        collision_bias: COLLISION_BIAS,
        persistence: COLLISION_PERSISTENCE,
        ball_radius: radius,
        ball_mass: mass,
        // pymunk's moment_for_circle(m, 0, r): a uniform disc.
        ball_moment: mass * radius * radius / 2.0,
        friction: f64::from(config.ball_friction) * f64::from(STATIC_FRICTION),
        elasticity: f64::from(config.ball_elasticity) * f64::from(STATIC_ELASTICITY),
    }
}
