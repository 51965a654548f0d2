//! Box2D's first two position solves, replayed on each walker before the
//! first rapier step (see `Game::settle`).
//!
//! The reference's reset pose opens each hip by 0.53 m and bends each knee
//! past its limit. Box2D closes these errors in its position solver, which
//! moves bodies and gives them no velocity. This module copies that solver:
//! Box2D 2.3's `b2RevoluteJoint::SolvePositionConstraints`,
//! `b2ContactSolver::SolvePositionConstraints` and `b2CollideEdgeAndPolygon`,
//! run as non-linear Gauss-Seidel with 60 iterations. It works on the
//! walker's five bodies in three stages:
//!
//! 1. Step 1's solve. There are no contacts yet, because the feet start
//!    0.27 m above the ground. The joints close the gap, the hull rises to
//!    5.69 and the legs sink through the ground.
//! 2. Step 1's time of impact. Each body that crossed the terrain goes back
//!    along its sweep to where it touches, 1.5 cm up, as Box2D's TOI and its
//!    sub-step leave it. This reopens each knee by 0.2 m.
//! 3. Step 2's solve, with each foot's contacts against every segment it
//!    reaches. The knees fold to close the gap while the feet stay on the
//!    ground. A leg that the solve rolls over a kink of the terrain gets
//!    Box2D's time of impact again, which leaves that knee open. Box2D
//!    closes it in steps 3 and 4 (walker 2 of seed 0, walker 1 of seed 1:
//!    0.33 m open after step 2, closed by step 4). So the solve repeats, one
//!    round per step, until every joint is closed.
//!
//! Measured against the reference (`scripts/multiwalker_probe/startup.py`,
//! seed 0, zero action), and tested: stages 1 and 2 give Box2D's step-1 pose
//! within 7 mm and 5 mrad, and stage 3 gives its step-2 pose within 1.2 cm
//! and 0.025 rad, for the walker on the flat start pad. Walker 2's settled
//! legs (seed 0, uneven ground) come within 0.04 rad of Box2D's at step 5.
//!
//! Box2D integrates gravity and motors between and within these steps. They
//! are left out here: over two steps they move a body by millimetres.
//! Velocities are dropped as well, so the walkers start falling at the first
//! rapier step, where Box2D's start at step 3.

use rapier2d::prelude::*;

use crate::consts::{LEG_H, LEG_W};
use crate::terrain;
use crate::walker::{HIP_LIMITS, KNEE_LIMITS, Walker};

// Box2D 2.3's b2Settings.h (reference 2.1).
const LINEAR_SLOP: f64 = 0.005;
const ANGULAR_SLOP: f64 = 2.0 / 180.0 * std::f64::consts::PI;
const BAUMGARTE: f64 = 0.2;
const MAX_LINEAR_CORRECTION: f64 = 0.2;
const MAX_ANGULAR_CORRECTION: f64 = 8.0 / 180.0 * std::f64::consts::PI;
/// Polygon and edge skin; a contact's radius is the sum of both.
const POLYGON_RADIUS: f64 = 2.0 * LINEAR_SLOP;
const CONTACT_RADIUS: f64 = 2.0 * POLYGON_RADIUS;
/// The reference steps with 60 position iterations (`world.Step(1/FPS, 6*30, 2*30)`).
const POSITION_ITERATIONS: usize = 60;
/// The core distance at which Box2D's time of impact stops a body
/// (`b2TimeOfImpact`'s target, `max(slop, radius - 3 slop)`).
const TOI_TARGET: f64 = CONTACT_RADIUS - 3.0 * LINEAR_SLOP;
/// The time of impact's sub-step: its position iterations and Baumgarte
/// factor (`b2_toiBaugarte`).
const TOI_ITERATIONS: usize = 20;
const TOI_BAUMGARTE: f64 = 0.75;
/// Position solves replayed at most, one per Box2D step, until every joint
/// is closed.
const MAX_STEPS: usize = 6;

type V = (f64, f64);

fn rot((x, y): V, a: f64) -> V {
    let (s, c) = a.sin_cos();
    (c * x - s * y, s * x + c * y)
}
fn add(a: V, b: V) -> V {
    (a.0 + b.0, a.1 + b.1)
}
fn sub(a: V, b: V) -> V {
    (a.0 - b.0, a.1 - b.1)
}
fn scale(a: V, k: f64) -> V {
    (a.0 * k, a.1 * k)
}
fn cross(a: V, b: V) -> f64 {
    a.0 * b.1 - a.1 * b.0
}
fn dot(a: V, b: V) -> f64 {
    a.0 * b.0 + a.1 * b.1
}

/// A body as Box2D's solver holds it: centre of mass, angle, inverse mass
/// and inertia, and the centre's offset from the body's origin.
#[derive(Clone, Copy, Debug)]
struct Body {
    c: V,
    a: f64,
    inv_m: f64,
    inv_i: f64,
    com: V,
    half: V,
}

impl Body {
    fn origin(&self) -> V {
        sub(self.c, rot(self.com, self.a))
    }
    /// A point given in the body's frame (about its origin), in the world.
    fn world(&self, local: V) -> V {
        add(self.origin(), rot(local, self.a))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Limit {
    Inactive,
    Lower,
    Upper,
}

#[derive(Clone, Copy, Debug)]
struct Joint {
    a: usize,
    b: usize,
    /// Anchors in each body's frame, about its origin.
    anchor_a: V,
    anchor_b: V,
    lower: f64,
    upper: f64,
    reference: f64,
    limit: Limit,
}

impl Joint {
    fn angle(&self, bodies: &[Body]) -> f64 {
        bodies[self.b].a - bodies[self.a].a - self.reference
    }

    /// How far apart the two anchors are.
    fn gap(&self, bodies: &[Body]) -> f64 {
        let (ba, bb) = (&bodies[self.a], &bodies[self.b]);
        let d = sub(bb.world(self.anchor_b), ba.world(self.anchor_a));
        dot(d, d).sqrt()
    }

    /// The limit state `InitVelocityConstraints` sets at a step's start.
    fn set_limit(&mut self, bodies: &[Body]) {
        let angle = self.angle(bodies);
        self.limit = if angle <= self.lower {
            Limit::Lower
        } else if angle >= self.upper {
            Limit::Upper
        } else {
            Limit::Inactive
        };
    }

    /// One position iteration; true when within the slops.
    fn solve(&self, bodies: &mut [Body]) -> bool {
        let (mut ba, mut bb) = (bodies[self.a], bodies[self.b]);
        let mut angular_error = 0.0;
        let inv_i = ba.inv_i + bb.inv_i;
        if self.limit != Limit::Inactive && inv_i > 0.0 {
            let angle = bb.a - ba.a - self.reference;
            let c = match self.limit {
                Limit::Lower => {
                    let c = angle - self.lower;
                    angular_error = -c;
                    (c + ANGULAR_SLOP).clamp(-MAX_ANGULAR_CORRECTION, 0.0)
                }
                Limit::Upper => {
                    let c = angle - self.upper;
                    angular_error = c;
                    (c - ANGULAR_SLOP).clamp(0.0, MAX_ANGULAR_CORRECTION)
                }
                Limit::Inactive => 0.0,
            };
            let impulse = -c / inv_i;
            ba.a -= ba.inv_i * impulse;
            bb.a += bb.inv_i * impulse;
        }
        let ra = rot(sub(self.anchor_a, ba.com), ba.a);
        let rb = rot(sub(self.anchor_b, bb.com), bb.a);
        let c = sub(add(bb.c, rb), add(ba.c, ra));
        let position_error = dot(c, c).sqrt();
        let m = ba.inv_m + bb.inv_m;
        let k11 = m + ba.inv_i * ra.1 * ra.1 + bb.inv_i * rb.1 * rb.1;
        let k12 = -ba.inv_i * ra.0 * ra.1 - bb.inv_i * rb.0 * rb.1;
        let k22 = m + ba.inv_i * ra.0 * ra.0 + bb.inv_i * rb.0 * rb.0;
        let det = k11 * k22 - k12 * k12;
        if det != 0.0 {
            let inv = 1.0 / det;
            // impulse = -K^-1 C
            let p = (
                -inv * (k22 * c.0 - k12 * c.1),
                -inv * (k11 * c.1 - k12 * c.0),
            );
            ba.c = sub(ba.c, scale(p, ba.inv_m));
            ba.a -= ba.inv_i * cross(ra, p);
            bb.c = add(bb.c, scale(p, bb.inv_m));
            bb.a += bb.inv_i * cross(rb, p);
        }
        bodies[self.a] = ba;
        bodies[self.b] = bb;
        position_error <= LINEAR_SLOP && angular_error <= ANGULAR_SLOP
    }
}

/// One point of a Box2D manifold between a terrain segment (body A,
/// fixed) and a leg's box (body B), as `b2PositionSolverManifold` reads it.
#[derive(Clone, Copy, Debug)]
enum Contact {
    /// The segment's face is the reference: a world plane and a point fixed
    /// in the box (about its origin).
    FaceA {
        body: usize,
        plane_point: V,
        normal: V,
        local_point: V,
    },
    /// The box's face is the reference: a plane fixed in the box and a
    /// world point (a segment end, or a clip on the box's face).
    FaceB {
        body: usize,
        local_plane_point: V,
        local_normal: V,
        point: V,
    },
}

impl Contact {
    /// The separation, the world point and the normal from A to B.
    fn read(&self, bodies: &[Body]) -> (usize, f64, V, V) {
        match *self {
            Contact::FaceA {
                body,
                plane_point,
                normal,
                local_point,
            } => {
                let p = bodies[body].world(local_point);
                (
                    body,
                    dot(sub(p, plane_point), normal) - CONTACT_RADIUS,
                    p,
                    normal,
                )
            }
            Contact::FaceB {
                body,
                local_plane_point,
                local_normal,
                point,
            } => {
                let b = &bodies[body];
                let normal = rot(local_normal, b.a);
                let plane = b.world(local_plane_point);
                let separation = dot(sub(point, plane), normal) - CONTACT_RADIUS;
                (body, separation, point, scale(normal, -1.0))
            }
        }
    }

    /// One position iteration with Box2D's Baumgarte factor `beta`; returns
    /// the separation before it.
    fn solve(&self, bodies: &mut [Body], beta: f64) -> f64 {
        let (k, separation, p, normal) = self.read(bodies);
        let b = &mut bodies[k];
        let r = sub(p, b.c);
        let c = (beta * (separation + LINEAR_SLOP)).clamp(-MAX_LINEAR_CORRECTION, 0.0);
        let rn = cross(r, normal);
        let mass = b.inv_m + b.inv_i * rn * rn;
        if mass > 0.0 {
            let impulse = scale(normal, -c / mass);
            b.c = add(b.c, scale(impulse, b.inv_m));
            b.a += b.inv_i * cross(r, impulse);
        }
        separation
    }
}

/// `b2ClipSegmentToLine`: the part of segment `v` on the side of the line
/// `dot(normal, x) = offset` where the dot is smaller.
fn clip(v: [V; 2], normal: V, offset: f64) -> Vec<V> {
    let d0 = dot(normal, v[0]) - offset;
    let d1 = dot(normal, v[1]) - offset;
    let mut out = Vec::with_capacity(2);
    if d0 <= 0.0 {
        out.push(v[0]);
    }
    if d1 <= 0.0 {
        out.push(v[1]);
    }
    if d0 * d1 < 0.0 {
        let t = d0 / (d0 - d1);
        out.push(add(v[0], scale(sub(v[1], v[0]), t)));
    }
    out
}

/// Box2D 2.3's `b2CollideEdgeAndPolygon` (`b2EPCollider`, an edge with no
/// neighbours) of the segment `v1`-`v2` and body `k`'s box, in world
/// coordinates (the terrain's bodies sit at the origin).
fn collide(v1: V, v2: V, bodies: &[Body], k: usize) -> Vec<Contact> {
    const RELATIVE_TOL: f64 = 0.98;
    const ABSOLUTE_TOL: f64 = 0.001;
    let b = &bodies[k];
    let local_vertices = corners(b.half);
    let local_normals: [V; 4] = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)];
    let vertices = local_vertices.map(|v| b.world(v));
    let normals = local_normals.map(|n| rot(n, b.a));
    let centroid = b.world((0.0, 0.0));
    let e = sub(v2, v1);
    let len = dot(e, e).sqrt();
    if len <= 0.0 {
        return Vec::new();
    }
    let e = scale(e, 1.0 / len);
    let normal1 = (e.1, -e.0);
    let front = dot(normal1, sub(centroid, v1)) >= 0.0;
    let normal = if front { normal1 } else { scale(normal1, -1.0) };
    // The edge's axis.
    let edge_sep = vertices
        .iter()
        .map(|&v| dot(normal, sub(v, v1)))
        .fold(f64::INFINITY, f64::min);
    if edge_sep > CONTACT_RADIUS {
        return Vec::new();
    }
    // The box's axes (with no neighbours every one is admissible).
    let mut poly: Option<(usize, f64)> = None;
    for (i, &n) in normals.iter().enumerate() {
        let n = scale(n, -1.0);
        let s = dot(n, sub(vertices[i], v1)).min(dot(n, sub(vertices[i], v2)));
        if s > CONTACT_RADIUS {
            return Vec::new();
        }
        if poly.is_none_or(|(_, best)| s > best) {
            poly = Some((i, s));
        }
    }
    let use_poly = poly.filter(|&(_, s)| s > RELATIVE_TOL * edge_sep + ABSOLUTE_TOL);
    // The reference face (rf) and the incident edge (ie).
    let (ref_v1, ref_v2, ref_normal, incident) = match use_poly {
        None => {
            let best = (0..4)
                .min_by(|&a, &c| dot(normal, normals[a]).total_cmp(&dot(normal, normals[c])))
                .unwrap_or(0);
            let ie = [vertices[best], vertices[(best + 1) % 4]];
            if front {
                (v1, v2, normal1, ie)
            } else {
                (v2, v1, scale(normal1, -1.0), ie)
            }
        }
        Some((i, _)) => (vertices[i], vertices[(i + 1) % 4], normals[i], [v1, v2]),
    };
    let side1 = (ref_normal.1, -ref_normal.0);
    let side2 = scale(side1, -1.0);
    let clipped = clip(incident, side1, dot(side1, ref_v1));
    if clipped.len() < 2 {
        return Vec::new();
    }
    let clipped = clip([clipped[0], clipped[1]], side2, dot(side2, ref_v2));
    if clipped.len() < 2 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for &p in clipped.iter().take(2) {
        if dot(ref_normal, sub(p, ref_v1)) > CONTACT_RADIUS {
            continue;
        }
        out.push(match use_poly {
            None => Contact::FaceA {
                body: k,
                plane_point: ref_v1,
                normal: ref_normal,
                // Into the box's frame, about its origin.
                local_point: rot(sub(p, b.origin()), -b.a),
            },
            Some((i, _)) => Contact::FaceB {
                body: k,
                local_plane_point: local_vertices[i],
                local_normal: local_normals[i],
                point: p,
            },
        });
    }
    out
}

/// The four corners of a box of half extents `half`, about its origin.
fn corners(half: V) -> [V; 4] {
    [
        (-half.0, -half.1),
        (half.0, -half.1),
        (half.0, half.1),
        (-half.0, half.1),
    ]
}

/// The lowest distance of a body's box corners above the terrain.
fn clearance(body: &Body, ys: &[f64]) -> f64 {
    corners(body.half)
        .iter()
        .map(|&k| {
            let p = body.world(k);
            p.1 - terrain::height_at(ys, p.0)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Runs Box2D's position iterations over `joints` and `contacts`, stopping
/// early as `b2Island::Solve` does once both are within the slops.
fn position_solve(bodies: &mut [Body], joints: &[Joint], contacts: &[Contact]) {
    for _ in 0..POSITION_ITERATIONS {
        let mut min_separation: f64 = 0.0;
        for c in contacts {
            min_separation = min_separation.min(c.solve(bodies, BAUMGARTE));
        }
        let contacts_ok = min_separation >= -3.0 * LINEAR_SLOP;
        let mut joints_ok = true;
        for j in joints {
            joints_ok &= j.solve(bodies);
        }
        if contacts_ok && joints_ok {
            break;
        }
    }
}

/// A body's origin and angle, `(x, y, angle)`.
pub type Pose = (f64, f64, f64);

/// Walker bodies' poses (`[hull, upper(-1), lower(-1), upper(+1),
/// lower(+1)]`) after the replay of Box2D's step 1 (stages 1 and 2) and of
/// its step 2 (stage 3).
#[derive(Clone, Copy, Debug)]
pub struct Replay {
    pub step1: [Pose; 5],
    pub step2: [Pose; 5],
    /// After the further solves that close what step 2 left open.
    pub settled: [Pose; 5],
}

fn poses(bodies: &[Body]) -> [Pose; 5] {
    let pose = |k: usize| {
        let o = bodies[k].origin();
        (o.0, o.1, bodies[k].a)
    };
    [pose(0), pose(1), pose(2), pose(3), pose(4)]
}

/// Replays Box2D's first two position solves on `walker` as it stands in
/// `world`, over the terrain `ys`; the world is left as it is.
pub fn replay(world: &PhysicsWorld, walker: &Walker, ys: &[f64]) -> Replay {
    let handles = walker.bodies();
    let mut bodies: Vec<Body> = handles
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let b = &world.bodies[h];
            let props = &b.mass_properties().local_mprops;
            let t = b.translation();
            let a = f64::from(b.rotation().angle());
            let com = (f64::from(props.local_com.x), f64::from(props.local_com.y));
            let origin = (f64::from(t.x), f64::from(t.y));
            Body {
                c: add(origin, rot(com, a)),
                a,
                inv_m: f64::from(props.inv_mass),
                inv_i: f64::from(props.inv_principal_inertia),
                com,
                // The hull never reaches the ground here; it gets no box.
                half: match k {
                    0 => (0.0, 0.0),
                    1 | 3 => (LEG_W / 2.0, LEG_H / 2.0),
                    _ => (0.8 * LEG_W / 2.0, LEG_H / 2.0),
                },
            }
        })
        .collect();
    let index = |h: RigidBodyHandle| handles.iter().position(|&x| x == h);
    let mut joints: Vec<Joint> = Vec::with_capacity(4);
    for (k, j) in walker.joints.iter().enumerate() {
        let (Some(a), Some(b), Some(data)) = (
            index(j.body_a),
            index(j.body_b),
            world.impulse_joints.get(j.handle).map(|x| &x.data),
        ) else {
            continue;
        };
        let limits = if k % 2 == 0 { HIP_LIMITS } else { KNEE_LIMITS };
        let anchor = |v: Vector| (f64::from(v.x), f64::from(v.y));
        joints.push(Joint {
            a,
            b,
            anchor_a: anchor(data.local_frame1.translation),
            anchor_b: anchor(data.local_frame2.translation),
            lower: f64::from(limits[0]),
            upper: f64::from(limits[1]),
            reference: j.reference_angle,
            limit: Limit::Inactive,
        });
    }

    // 1. Step 1: joints alone.
    let start = bodies.clone();
    for j in &mut joints {
        j.set_limit(&bodies);
    }
    position_solve(&mut bodies, &joints, &[]);
    // 2. Step 1's time of impact, for the legs that crossed the terrain.
    time_of_impact(&mut bodies, &start, ys);
    let step1 = poses(&bodies);

    // 3. Step 2 (and on, while a joint is still open): joints and contacts,
    //    then the time of impact again for a leg the solve pushed into the
    //    ground.
    let mut step2 = step1;
    for step in 0..MAX_STEPS {
        let before = bodies.clone();
        let contacts = contacts(&bodies, ys);
        for j in &mut joints {
            j.set_limit(&bodies);
        }
        position_solve(&mut bodies, &joints, &contacts);
        time_of_impact(&mut bodies, &before, ys);
        if step == 0 {
            step2 = poses(&bodies);
        }
        if joints.iter().all(|j| j.gap(&bodies) <= LINEAR_SLOP) {
            break;
        }
    }
    Replay {
        step1,
        step2,
        settled: poses(&bodies),
    }
}

/// How far past Box2D's time-of-impact target a leg at `b` is, along the
/// axes its time of impact judges a sweep by (negative: touching): the
/// lowest corner against the terrain, and each terrain point in `under`
/// (those beneath the bottom face at the sweep's start, whose axis is that
/// face's normal) against the bottom face.
fn toi_margin(b: &Body, under: &[V], ys: &[f64]) -> f64 {
    let face_normal = rot((0.0, -1.0), b.a);
    let face_point = b.world((0.0, -b.half.1));
    under
        .iter()
        .map(|&v| dot(sub(v, face_point), face_normal))
        .fold(clearance(b, ys), f64::min)
        - TOI_TARGET
}

/// Box2D's time of impact for each leg that a solve moved from `start` to
/// a pose Box2D counts as touching the terrain: back along its sweep
/// (centre and angle moving linearly) to where it first touches, then its
/// sub-step's position solve.
///
/// Like `b2TimeOfImpact`, this judges a sweep by its end, along the
/// separating axes of its start: a corner below the terrain, or a terrain
/// point that was under the foot's bottom face and is now inside its plane
/// (the foot rolled over a kink of the terrain).
fn time_of_impact(bodies: &mut [Body], start: &[Body], ys: &[f64]) {
    for k in 1..bodies.len() {
        let (s, end) = (start[k], bodies[k]);
        let at = |alpha: f64| Body {
            c: add(scale(s.c, 1.0 - alpha), scale(end.c, alpha)),
            a: s.a * (1.0 - alpha) + end.a * alpha,
            ..end
        };
        // Terrain points under the bottom face at the start, within the
        // broad phase's 0.1 m margin of it.
        let tangent = rot((1.0, 0.0), s.a);
        let face_point = s.world((0.0, -s.half.1));
        let face_normal = rot((0.0, -1.0), s.a);
        let under: Vec<V> = (0..ys.len())
            .map(|i| (terrain::x(i), ys[i]))
            .filter(|&v| {
                let d = sub(v, face_point);
                dot(d, tangent).abs() <= s.half.0 + CONTACT_RADIUS
                    && (0.0..=0.1).contains(&dot(d, face_normal))
            })
            .collect();
        if toi_margin(&at(0.0), &under, ys) < 0.0 || toi_margin(&end, &under, ys) >= 0.0 {
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if toi_margin(&at(mid), &under, ys) >= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        bodies[k] = at(lo);
        // The sub-step's position solve (`SolveTOIPositionConstraints`):
        // this leg's contacts alone, at Box2D's TOI Baumgarte factor.
        let contacts = contacts_of(bodies, k, ys);
        for _ in 0..TOI_ITERATIONS {
            let mut min_separation: f64 = 0.0;
            for c in &contacts {
                min_separation = min_separation.min(c.solve(bodies, TOI_BAUMGARTE));
            }
            if min_separation >= -1.5 * LINEAR_SLOP {
                break;
            }
        }
    }
}

/// Every contact point of leg `k` with the segments near it (Box2D's broad
/// phase pairs a leg with every edge body whose box its own, 0.1 m fatter,
/// overlaps; the narrow phase drops the rest).
fn contacts_of(bodies: &[Body], k: usize, ys: &[f64]) -> Vec<Contact> {
    let xs = corners(bodies[k].half).map(|c| bodies[k].world(c).0);
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min) - 0.2;
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.2;
    let mut out = Vec::new();
    for i in 0..ys.len().saturating_sub(1) {
        let (x1, x2) = (terrain::x(i), terrain::x(i + 1));
        if x2 < lo || x1 > hi {
            continue;
        }
        out.extend(collide((x1, ys[i]), (x2, ys[i + 1]), bodies, k));
    }
    out
}

/// Every leg's contact points.
fn contacts(bodies: &[Body], ys: &[f64]) -> Vec<Contact> {
    (1..bodies.len())
        .flat_map(|k| contacts_of(bodies, k, ys))
        .collect()
}

/// Puts `walker`'s bodies where [`replay`] leaves them after step 2, at rest.
pub fn settle(world: &mut PhysicsWorld, walker: &Walker, ys: &[f64]) {
    let replay = replay(world, walker, ys);
    for (&h, &(x, y, a)) in walker.bodies().iter().zip(&replay.settled) {
        let body = &mut world.bodies[h];
        body.set_translation(Vector::new(x as f32, y as f32), false);
        body.set_rotation(Rotation::new(a as f32), false);
        body.set_linvel(Vector::ZERO, false);
        body.set_angvel(0.0, false);
    }
}
