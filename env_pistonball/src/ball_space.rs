//! The ball's physics: Chipmunk's step (pymunk 7.4's `cpSpaceStep`) for a space whose
//! only dynamic body is one circle, every other shape a static or kinematic segment
//! with zero velocity (the walls and the teleported pistons).
//!
//! Why not a general engine: the reference's dynamics at the V notch between two
//! pistons are Chipmunk's own unconverged result of 10 warm-started sequential sweeps
//! over its contacts (see `game.rs`, module docs). Rapier's solver converges
//! elsewhere, so its ball left the reference's path within a few cycles whatever its
//! parameters. With one dynamic body and at most three touching shapes, Chipmunk's
//! contact model is small, and it is reproduced here line for line, in doubles as
//! pymunk computes:
//!
//! - `cpBodyUpdatePosition`: the position moves by (v + v_bias) dt and the angle by
//!   (w + w_bias) dt, then the bias velocities are reset; this happens first.
//! - `CircleToSegment`: one contact per touching shape, normal from the ball's centre
//!   to the closest point of the segment, only while the shapes overlap.
//! - `cpArbiterUpdate` / `cpSpaceArbiterSetFilter`: an arbiter per touching shape that
//!   keeps its accumulated impulses; a shape that stops touching keeps its arbiter
//!   (cached) for `collision_persistence` = 3 steps, and one that touches again within
//!   them starts from its old impulses without applying them first (Chipmunk's
//!   "first collision" state).
//! - `cpArbiterPreStep`: mass normal and tangent, bias = -(1 - 0.0001^dt) min(0,
//!   dist + slop) / dt, bounce = e x the normal velocity (before gravity).
//! - `cpBodyUpdateVelocity`: gravity added (no damping: pymunk's damping is 1).
//! - `cpArbiterApplyCachedImpulse` (warm start, dt_coef 1) then 10 sweeps of
//!   `cpArbiterApplyImpulse`: bias impulse into the bias velocity, normal impulse
//!   clamped >= 0, friction clamped to friction x the accumulated normal impulse.
//!
//! The order of the arbiters (the order in which each sweep visits the contacts) is
//! the one thing not copied: Chipmunk's is the order in which its bounding-box tree
//! reports the pairs, which depends on the tree's history. Which contact is visited
//! first decides a V-notch impact, since that one takes almost the whole impulse (a
//! ball dropped onto a flat top beside a neighbour's rounded end: 196.9 units on the
//! flat top, 0 on the end in the reference). Where the ball touches two or more
//! pistons, the reference solves them right to left in 75% of the steps
//! (`reference_check/contact_order.py`: 1,174 of 1,568 steps over 30 heuristic
//! episodes; left to right in 355). So here the contacts are solved from the last
//! shape to the first: pistons right to left, then the walls (right, bottom, left,
//! top). Of four simple orders tried against the reference traces (shape order, its
//! reverse, oldest arbiter first, newest first) this one follows them best
//! (`docs/measurements/fidelity-2026-12-16.md`); the steps where Chipmunk's tree gives the other
//! order are what is left of the difference (a slowly rolling ball crossing
//! notches).

/// A segment shape with a radius (a capsule), in world coordinates: its body's
/// position plus its local end points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The body's position (Chipmunk's `body->p`; the walls' static body is at 0).
    pub body: [f64; 2],
    /// End points relative to the body.
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub radius: f64,
}

/// The ball's body: position, velocity, bias velocity, angle, angular velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallBody {
    pub p: [f64; 2],
    pub v: [f64; 2],
    pub v_bias: [f64; 2],
    pub a: f64,
    pub w: f64,
    pub w_bias: f64,
}

impl BallBody {
    /// At (x, y), at rest, angle 0, spinning at `w`.
    pub fn at_rest(x: f64, y: f64, w: f64) -> BallBody {
        BallBody {
            p: [x, y],
            v: [0.0, 0.0],
            v_bias: [0.0, 0.0],
            a: 0.0,
            w,
            w_bias: 0.0,
        }
    }
}

/// Constants of the space and the ball (pymunk's values, `docs/spec`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpaceParams {
    pub gravity: [f64; 2],
    pub iterations: usize,
    /// Chipmunk's `collision_slop` (pistonball stores 0.1 as a float: 0.1000000015).
    pub slop: f64,
    /// Chipmunk's `collision_bias`: the overlap left after one second.
    pub collision_bias: f64,
    /// Steps an arbiter survives without contact.
    pub persistence: u64,
    pub ball_radius: f64,
    pub ball_mass: f64,
    pub ball_moment: f64,
    /// Friction and elasticity of the contact (the ball's times the shape's).
    pub friction: f64,
    pub elasticity: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ArbiterState {
    FirstCollision,
    Normal,
    Cached,
}

/// Chipmunk's arbiter for the ball and one shape, with its single contact.
#[derive(Clone, Copy, Debug)]
struct Arbiter {
    shape: usize,
    state: ArbiterState,
    /// The step this arbiter last touched.
    stamp: u64,
    /// Whether it has a contact (Chipmunk's `count`, 0 or 1 for circle-segment).
    touching: bool,
    n: [f64; 2],
    /// Contact point relative to the ball's centre.
    r1: [f64; 2],
    dist: f64,
    n_mass: f64,
    t_mass: f64,
    bias: f64,
    j_bias: f64,
    bounce: f64,
    jn_acc: f64,
    jt_acc: f64,
}

/// The space: the ball, the shapes it can touch, and the arbiters.
#[derive(Clone, Debug)]
pub struct BallSpace {
    pub params: SpaceParams,
    pub ball: BallBody,
    /// The walls, then the pistons left to right; detected and solved in the
    /// reverse order (module docs).
    pub shapes: Vec<Segment>,
    arbiters: Vec<Arbiter>,
    /// Indices into `arbiters` of those in contact this step, in solving order.
    active: Vec<usize>,
    stamp: u64,
}

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn mul(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
/// Chipmunk's `cpvperp`: rotated +90 degrees.
fn perp(a: [f64; 2]) -> [f64; 2] {
    [-a[1], a[0]]
}
/// Chipmunk's `cpvrotate(n, (x, y))`.
fn rotate(n: [f64; 2], v: [f64; 2]) -> [f64; 2] {
    [n[0] * v[0] - n[1] * v[1], n[0] * v[1] + n[1] * v[0]]
}

/// Chipmunk's `CircleToSegment`: the contact normal (ball to segment), the contact
/// point on the ball relative to its centre, and the signed distance (< 0: overlap).
fn circle_to_segment(center: [f64; 2], r: f64, seg: &Segment) -> Option<([f64; 2], [f64; 2], f64)> {
    let seg_a = add(seg.body, seg.a);
    let seg_b = add(seg.body, seg.b);
    let seg_delta = sub(seg_b, seg_a);
    let t = (dot(seg_delta, sub(center, seg_a)) / dot(seg_delta, seg_delta)).clamp(0.0, 1.0);
    let closest = add(seg_a, mul(seg_delta, t));
    let mindist = r + seg.radius;
    let delta = sub(closest, center);
    let distsq = dot(delta, delta);
    if distsq >= mindist * mindist {
        return None;
    }
    let dist = distsq.sqrt();
    // Coincident centres: Chipmunk falls back to the segment's normal; a ball never
    // gets its centre onto a piston's axis here, any unit normal will do.
    let n = if dist != 0.0 {
        mul(delta, 1.0 / dist)
    } else {
        [0.0, 1.0]
    };
    let p1 = add(center, mul(n, r));
    let p2 = sub(closest, mul(n, seg.radius));
    // As `cpArbiterUpdate` and `cpArbiterPreStep` compute them: offsets from each
    // body, then the distance from the offsets and the bodies' separation.
    let (r1, r2) = (sub(p1, center), sub(p2, seg.body));
    let dist = dot(add(sub(r2, r1), sub(seg.body, center)), n);
    Some((n, r1, dist))
}

impl BallSpace {
    pub fn new(params: SpaceParams, ball: BallBody, shapes: Vec<Segment>) -> BallSpace {
        BallSpace {
            params,
            ball,
            shapes,
            arbiters: Vec::with_capacity(4),
            active: Vec::with_capacity(4),
            stamp: 0,
        }
    }

    /// Moves shape `i`'s body (a piston teleport: its velocity stays 0).
    pub fn set_shape_body(&mut self, i: usize, body: [f64; 2]) {
        self.shapes[i].body = body;
    }

    /// How many shapes the ball touches now.
    pub fn contact_count(&self) -> usize {
        self.active.len()
    }

    /// One `cpSpaceStep(dt)`.
    pub fn step(&mut self, dt: f64) {
        self.stamp += 1;
        for &k in &self.active {
            self.arbiters[k].state = ArbiterState::Normal;
        }
        self.active.clear();
        self.integrate_position(dt);
        self.collide();
        self.filter_arbiters();
        self.pre_step(dt);
        let b = &mut self.ball;
        b.v = add(b.v, mul(self.params.gravity, dt));
        for idx in 0..self.active.len() {
            let arb = self.arbiters[self.active[idx]];
            if arb.state != ArbiterState::FirstCollision {
                self.apply_impulse(arb.r1, rotate(arb.n, [arb.jn_acc, arb.jt_acc]));
            }
        }
        for _ in 0..self.params.iterations {
            for idx in 0..self.active.len() {
                self.apply_contact_impulse(self.active[idx]);
            }
        }
    }

    fn integrate_position(&mut self, dt: f64) {
        let b = &mut self.ball;
        b.p = add(b.p, mul(add(b.v, b.v_bias), dt));
        b.a += (b.w + b.w_bias) * dt;
        b.v_bias = [0.0, 0.0];
        b.w_bias = 0.0;
    }

    /// Narrow phase against every shape, in solving order (last shape first); updates
    /// or creates the touching shapes' arbiters (`cpArbiterUpdate`).
    fn collide(&mut self) {
        let (center, r) = (self.ball.p, self.params.ball_radius);
        for (i, seg) in self.shapes.iter().enumerate().rev() {
            // Cheap reject on x first: most pistons are far from the ball.
            let (x0, x1) = {
                let xa = seg.body[0] + seg.a[0];
                let xb = seg.body[0] + seg.b[0];
                (xa.min(xb) - seg.radius, xa.max(xb) + seg.radius)
            };
            if center[0] + r < x0 || center[0] - r > x1 {
                continue;
            }
            let Some((n, r1, dist)) = circle_to_segment(center, r, seg) else {
                continue;
            };
            let k = match self.arbiters.iter().position(|a| a.shape == i) {
                Some(k) => k,
                None => {
                    self.arbiters.push(Arbiter {
                        shape: i,
                        state: ArbiterState::FirstCollision,
                        stamp: 0,
                        touching: false,
                        n,
                        r1,
                        dist,
                        n_mass: 0.0,
                        t_mass: 0.0,
                        bias: 0.0,
                        j_bias: 0.0,
                        bounce: 0.0,
                        jn_acc: 0.0,
                        jt_acc: 0.0,
                    });
                    self.arbiters.len() - 1
                }
            };
            let arb = &mut self.arbiters[k];
            // The single contact has hash 0 each step, so it inherits the old
            // contact's impulses whenever the arbiter had one.
            if !arb.touching {
                arb.jn_acc = 0.0;
                arb.jt_acc = 0.0;
            }
            arb.touching = true;
            arb.n = n;
            arb.r1 = r1;
            arb.dist = dist;
            if arb.state == ArbiterState::Cached {
                arb.state = ArbiterState::FirstCollision;
            }
            arb.stamp = self.stamp;
            self.active.push(k);
        }
    }

    /// `cpSpaceArbiterSetFilter`: arbiters not touched this step become cached, and
    /// are dropped after `persistence` steps.
    fn filter_arbiters(&mut self) {
        let (stamp, persistence) = (self.stamp, self.params.persistence);
        for arb in self.arbiters.iter_mut() {
            let ticks = stamp - arb.stamp;
            if ticks >= 1 && arb.state != ArbiterState::Cached {
                arb.state = ArbiterState::Cached;
            }
        }
        if self.arbiters.iter().any(|a| stamp - a.stamp >= persistence) {
            self.arbiters.retain(|a| stamp - a.stamp < persistence);
            // Indices moved: find the active ones again (last shape first).
            self.active.clear();
            let mut order: Vec<(usize, usize)> = self
                .arbiters
                .iter()
                .enumerate()
                .filter(|(_, a)| a.stamp == stamp)
                .map(|(k, a)| (a.shape, k))
                .collect();
            order.sort_unstable_by(|a, b| b.cmp(a));
            self.active.extend(order.into_iter().map(|(_, k)| k));
        }
    }

    fn pre_step(&mut self, dt: f64) {
        let p = self.params;
        let bias_coef = 1.0 - p.collision_bias.powf(dt);
        let (m_inv, i_inv) = (1.0 / p.ball_mass, 1.0 / p.ball_moment);
        let ball = self.ball;
        for &k in &self.active {
            let arb = &mut self.arbiters[k];
            let n = arb.n;
            // The other body has infinite mass: only the ball's terms.
            let kn = m_inv + i_inv * cross(arb.r1, n).powi(2);
            let kt = m_inv + i_inv * cross(arb.r1, perp(n)).powi(2);
            arb.n_mass = 1.0 / kn;
            arb.t_mass = 1.0 / kt;
            arb.bias = -bias_coef * (arb.dist + p.slop).min(0.0) / dt;
            arb.j_bias = 0.0;
            let vr = relative_velocity(&ball, arb.r1);
            arb.bounce = dot(vr, n) * p.elasticity;
        }
    }

    /// Chipmunk's `apply_impulses(ball, shape, r1, r2, j)` for a shape of infinite mass:
    /// the ball receives -j at r1.
    fn apply_impulse(&mut self, r1: [f64; 2], j: [f64; 2]) {
        let p = self.params;
        let b = &mut self.ball;
        b.v = sub(b.v, mul(j, 1.0 / p.ball_mass));
        b.w -= cross(r1, j) / p.ball_moment;
    }

    fn apply_bias_impulse(&mut self, r1: [f64; 2], j: [f64; 2]) {
        let p = self.params;
        let b = &mut self.ball;
        b.v_bias = sub(b.v_bias, mul(j, 1.0 / p.ball_mass));
        b.w_bias -= cross(r1, j) / p.ball_moment;
    }

    /// One `cpArbiterApplyImpulse` for the arbiter's contact.
    fn apply_contact_impulse(&mut self, k: usize) {
        let friction = self.params.friction;
        let ball = self.ball;
        let arb = &mut self.arbiters[k];
        let (n, r1) = (arb.n, arb.r1);
        // Relative velocities of the shape (at rest) against the ball.
        let vb1 = add(ball.v_bias, mul(perp(r1), ball.w_bias));
        let vr = relative_velocity(&ball, r1);
        let vbn = -dot(vb1, n);
        let vrn = dot(vr, n);
        let vrt = dot(vr, perp(n));

        let jbn = (arb.bias - vbn) * arb.n_mass;
        let jbn_old = arb.j_bias;
        arb.j_bias = (jbn_old + jbn).max(0.0);

        let jn = -(arb.bounce + vrn) * arb.n_mass;
        let jn_old = arb.jn_acc;
        arb.jn_acc = (jn_old + jn).max(0.0);

        let jt_max = friction * arb.jn_acc;
        let jt = -vrt * arb.t_mass;
        let jt_old = arb.jt_acc;
        arb.jt_acc = (jt_old + jt).clamp(-jt_max, jt_max);

        let bias_j = mul(n, arb.j_bias - jbn_old);
        let j = rotate(n, [arb.jn_acc - jn_old, arb.jt_acc - jt_old]);
        self.apply_bias_impulse(r1, bias_j);
        self.apply_impulse(r1, j);
    }
}

/// Chipmunk's `relative_velocity(ball, shape, r1, r2)` with the shape at rest: the
/// shape's contact point's velocity minus the ball's.
fn relative_velocity(ball: &BallBody, r1: [f64; 2]) -> [f64; 2] {
    mul(add(ball.v, mul(perp(r1), ball.w)), -1.0)
}
