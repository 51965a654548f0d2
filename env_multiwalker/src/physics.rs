//! The rapier world every episode gets fresh: its settings, what each
//! collider is (a [`Tag`] in its user data), the Box2D group rule as a
//! contact filter, and the contact log the episode rules read.

use std::sync::Mutex;

use rapier2d::prelude::*;

use crate::consts::FPS;

/// Solver sub-steps per 1/50 s step. Box2D runs 180 velocity and 60
/// position iterations in one step; rapier's soft solver converges through
/// sub-steps instead, and the walker's light legs on a heavy hull need more
/// than rapier's default 4 to hold the hip anchors together.
pub const SOLVER_ITERATIONS: usize = 8;

/// Box2D's polygon (and edge) skin: contacts start and rest at this
/// distance from each shape, which sets the stance height and when a touch
/// begins.
pub const SKIN: f32 = 0.01;

/// A velocity motor's damping; high enough that the motor acts as Box2D's
/// hard velocity constraint, bounded only by its torque.
pub const MOTOR_DAMPING: f32 = 1.0e6;

/// A collider's pose from its body's, not the collider's cached one: after a
/// teleport (and at reset) the cache waits for the next step, and the lidar
/// and the renderer read the world between steps.
pub fn collider_pose(world: &PhysicsWorld, collider: &Collider) -> Option<Pose> {
    match collider.parent() {
        Some(parent) => {
            Some(*world.bodies.get(parent)?.position() * *collider.position_wrt_parent()?)
        }
        None => Some(*collider.position()),
    }
}

/// What a collider is; stored in `Collider::user_data`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tag {
    Terrain,
    Package,
    Hull(usize),
    UpperLeg(usize),
    /// A lower leg, `side` 0 for the leg built with i = -1, 1 for i = +1.
    LowerLeg {
        walker: usize,
        side: usize,
    },
}

impl Tag {
    pub fn encode(self) -> u128 {
        let (kind, walker, side) = match self {
            Tag::Terrain => (0u128, 0, 0),
            Tag::Package => (1, 0, 0),
            Tag::Hull(w) => (2, w, 0),
            Tag::UpperLeg(w) => (3, w, 0),
            Tag::LowerLeg { walker, side } => (4, walker, side),
        };
        kind | ((walker as u128) << 8) | ((side as u128) << 72)
    }

    pub fn decode(data: u128) -> Option<Tag> {
        let walker = ((data >> 8) & u128::from(u64::MAX)) as usize;
        let side = (data >> 72) as usize;
        match data & 0xff {
            0 => Some(Tag::Terrain),
            1 => Some(Tag::Package),
            2 => Some(Tag::Hull(walker)),
            3 => Some(Tag::UpperLeg(walker)),
            4 => Some(Tag::LowerLeg { walker, side }),
            _ => None,
        }
    }

    /// The walker this collider belongs to, if any.
    pub fn walker(self) -> Option<usize> {
        match self {
            Tag::Hull(w) | Tag::UpperLeg(w) | Tag::LowerLeg { walker: w, .. } => Some(w),
            Tag::Terrain | Tag::Package => None,
        }
    }
}

/// The reference's gravity along y (m/s^2).
pub const GRAVITY: f32 = -10.0;

/// A fresh world with the reference's step. Its own gravity is zero:
/// [`kick_gravity`] gives each step's gravity as Box2D does.
pub fn new_world() -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0);
    world.integration_parameters.dt = (1.0 / FPS) as f32;
    world.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
    // Box2D warm-starts its joints; the chain hull-upper-lower converges
    // far better with it.
    world.integration_parameters.warmstart_joints = true;
    world
}

/// Gravity's velocity for one step, added to each of `bodies` that is awake and dynamic
/// before the world steps. Box2D integrates `v += g dt` once per step and
/// then moves by `v dt`; rapier's gravity is integrated in each of its
/// sub-steps, so a falling body moved `g dt^2 (N - 1) / 2N` (1.75 mm at
/// N = 8) less per step than Box2D's, an offset the open-loop comparison
/// found from a common state (docs/measurements/multiwalker-open-loop-2026-12-24.md).
pub fn kick_gravity(world: &mut PhysicsWorld, bodies: impl IntoIterator<Item = RigidBodyHandle>) {
    let dv = GRAVITY * world.integration_parameters.dt;
    // Only the given (the game's moving) bodies: `iter_mut` over the set
    // would mark every body modified, the terrain's fixed one too, and
    // rapier would then refit all its segments' boxes each step.
    for h in bodies {
        if let Some(body) = world.bodies.get_mut(h)
            && body.is_dynamic()
            && !body.is_sleeping()
        {
            let v = body.linvel();
            body.set_linvel(Vector::new(v.x, v.y + dv * body.gravity_scale()), false);
        }
    }
}

/// Box2D's rule for a shared negative `groupIndex`: the parts of one walker
/// never touch each other; every other pair collides.
pub struct GroupFilter;

impl PhysicsHooks for GroupFilter {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let walker = |h: ColliderHandle| {
            context
                .colliders
                .get(h)
                .and_then(|c| Tag::decode(c.user_data))
                .and_then(Tag::walker)
        };
        match (walker(context.collider1), walker(context.collider2)) {
            (Some(a), Some(b)) if a == b => None,
            _ => Some(SolverFlags::COMPUTE_RIGID_IMPULSES),
        }
    }
}

/// A begin (`true`) or end (`false`) of contact between two tagged
/// colliders; `None` for a collider already removed from the world.
pub type ContactEvent = (Option<Tag>, Option<Tag>, bool);

/// Collects one step's contact begins and ends, in rapier's order.
#[derive(Default)]
pub struct ContactLog {
    events: Mutex<Vec<ContactEvent>>,
}

impl ContactLog {
    /// Takes this step's events, leaving the log empty (and its buffer for
    /// the next step).
    pub fn drain_into(&mut self, out: &mut Vec<ContactEvent>) {
        let events = self.events.get_mut().unwrap_or_else(|e| e.into_inner());
        out.clear();
        out.append(events);
    }
}

impl EventHandler for ContactLog {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        let tag = |h: ColliderHandle| colliders.get(h).and_then(|c| Tag::decode(c.user_data));
        let entry = (
            tag(event.collider1()),
            tag(event.collider2()),
            event.started(),
        );
        // A poisoned lock only means another event panicked mid-push; the
        // vector itself is intact.
        self.events
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(entry);
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_round_trip() {
        for tag in [
            Tag::Terrain,
            Tag::Package,
            Tag::Hull(0),
            Tag::Hull(39),
            Tag::UpperLeg(7),
            Tag::LowerLeg { walker: 3, side: 0 },
            Tag::LowerLeg {
                walker: 12,
                side: 1,
            },
        ] {
            assert_eq!(Tag::decode(tag.encode()), Some(tag));
        }
        assert_eq!(Tag::decode(9), None);
    }
}
