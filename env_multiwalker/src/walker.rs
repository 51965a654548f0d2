//! One bipedal walker (reference 2.3): a hull, two legs of two boxes each,
//! four revolute joints with limits and motors, and the reads its
//! observation takes from them.

use rapier2d::prelude::*;

use crate::consts::{
    HULL_POLY, INIT_Y, LEG_DOWN, LEG_H, LEG_W, MOTORS_TORQUE, SCALE, SPEED_HIP, SPEED_KNEE,
};
use crate::physics::{MOTOR_DAMPING, SKIN, Tag};

pub const HIP_LIMITS: [f32; 2] = [-0.8, 1.1];
pub const KNEE_LIMITS: [f32; 2] = [-1.6, -0.1];

/// A joint's bodies and the reference angle its reading subtracts.
#[derive(Clone, Copy, Debug)]
pub struct Joint {
    pub handle: ImpulseJointHandle,
    pub body_a: RigidBodyHandle,
    pub body_b: RigidBodyHandle,
    pub reference_angle: f64,
}

/// A walker's handles, in the reference's orders: `legs = [upper(-1),
/// lower(-1), upper(+1), lower(+1)]`, `joints = [hip(-1), knee(-1), hip(+1),
/// knee(+1)]`.
#[derive(Clone, Debug)]
pub struct Walker {
    pub hull: RigidBodyHandle,
    pub legs: [RigidBodyHandle; 4],
    /// The collider of each of [`Walker::bodies`], in that order: what the
    /// lidar's rays can hit (kept, so no step has to collect them).
    pub colliders: [ColliderHandle; 5],
    pub joints: [Joint; 4],
    /// The two lower legs' contact flags, with the reference's quirk that any
    /// ending contact clears them.
    pub ground_contact: [bool; 2],
}

/// Wraps an angle difference into (-pi, pi]; the joints never swing a full
/// turn, so this equals Box2D's unwrapped difference.
pub fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(std::f64::consts::TAU);
    if r > std::f64::consts::PI {
        r - std::f64::consts::TAU
    } else {
        r
    }
}

fn part(
    world: &mut PhysicsWorld,
    (x, y, angle): (f64, f64, f64),
    shape: ColliderBuilder,
    density: f64,
    friction: f64,
    tag: Tag,
) -> (RigidBodyHandle, ColliderHandle) {
    // Box2D never sleeps these bodies in practice (the motors are set every
    // step), and it runs continuous collision against static shapes.
    let body = RigidBodyBuilder::dynamic()
        .translation(Vector::new(x as f32, y as f32))
        .rotation(angle as f32)
        .can_sleep(false)
        .ccd_enabled(true);
    let collider = shape
        .density(density as f32)
        .friction(friction as f32)
        .friction_combine_rule(CoefficientCombineRule::GeometricMean)
        .restitution(0.0)
        .contact_skin(SKIN)
        .user_data(tag.encode())
        .active_events(ActiveEvents::COLLISION_EVENTS)
        .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
    world.insert(body, collider)
}

fn revolute(
    world: &mut PhysicsWorld,
    a: RigidBodyHandle,
    b: RigidBodyHandle,
    anchor_a: (f64, f64),
    anchor_b: (f64, f64),
    limits: [f32; 2],
    motor_speed: f64,
) -> Joint {
    let angle_a = f64::from(world.bodies[a].rotation().angle());
    let angle_b = f64::from(world.bodies[b].rotation().angle());
    // pybox2d sets referenceAngle = bodyB.angle - bodyA.angle when none is
    // given; rapier measures (and limits) the angle from frame 1's rotation.
    let reference_angle = angle_b - angle_a;
    let joint = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(anchor_a.0 as f32, anchor_a.1 as f32))
        .local_anchor2(Vector::new(anchor_b.0 as f32, anchor_b.1 as f32))
        .limits(limits)
        .motor_model(MotorModel::ForceBased)
        .motor_velocity(motor_speed as f32, MOTOR_DAMPING)
        .motor_max_force(MOTORS_TORQUE as f32)
        .contacts_enabled(false)
        .build();
    let mut data: GenericJoint = joint.into();
    data.local_frame1.rotation = Rotation::new(reference_angle as f32);
    let handle = world.insert_impulse_joint(a, b, data);
    Joint {
        handle,
        body_a: a,
        body_b: b,
        reference_angle,
    }
}

impl Walker {
    /// Builds walker `index` at `x` in the reference's creation order (hull,
    /// upper(-1), hip, lower(-1), knee, upper(+1), hip, lower(+1), knee).
    pub fn build(world: &mut PhysicsWorld, index: usize, x: f64) -> Walker {
        let hull_points: Vec<Vector> = HULL_POLY
            .iter()
            .map(|&(px, py)| Vector::new((px / SCALE) as f32, (py / SCALE) as f32))
            .collect();
        // Five distinct points of a convex polygon: the hull always exists.
        let hull_shape = ColliderBuilder::convex_hull(&hull_points)
            .unwrap_or_else(|| ColliderBuilder::cuboid(1.0, 0.3));
        let (hull, hull_collider) = part(
            world,
            (x, INIT_Y, 0.0),
            hull_shape,
            5.0,
            0.1,
            Tag::Hull(index),
        );
        let mut legs = Vec::with_capacity(4);
        let mut leg_colliders = Vec::with_capacity(4);
        let mut joints = Vec::with_capacity(4);
        for (side, i) in [-1.0f64, 1.0].into_iter().enumerate() {
            let (upper, upper_collider) = part(
                world,
                (x, INIT_Y - LEG_H / 2.0 - LEG_DOWN, i * 0.05),
                ColliderBuilder::cuboid((LEG_W / 2.0) as f32, (LEG_H / 2.0) as f32),
                1.0,
                0.2,
                Tag::UpperLeg(index),
            );
            joints.push(revolute(
                world,
                hull,
                upper,
                (0.0, LEG_DOWN),
                (0.0, LEG_H / 2.0),
                HIP_LIMITS,
                i,
            ));
            let (lower, lower_collider) = part(
                world,
                (x, INIT_Y - LEG_H * 3.0 / 2.0 - LEG_DOWN, i * 0.05),
                ColliderBuilder::cuboid((0.8 * LEG_W / 2.0) as f32, (LEG_H / 2.0) as f32),
                1.0,
                0.2,
                Tag::LowerLeg {
                    walker: index,
                    side,
                },
            );
            joints.push(revolute(
                world,
                upper,
                lower,
                (0.0, -LEG_H / 2.0),
                (0.0, LEG_H / 2.0),
                KNEE_LIMITS,
                1.0,
            ));
            legs.push(upper);
            legs.push(lower);
            leg_colliders.extend([upper_collider, lower_collider]);
        }
        Walker {
            hull,
            legs: [legs[0], legs[1], legs[2], legs[3]],
            colliders: [
                hull_collider,
                leg_colliders[0],
                leg_colliders[1],
                leg_colliders[2],
                leg_colliders[3],
            ],
            joints: [joints[0], joints[1], joints[2], joints[3]],
            ground_contact: [false; 2],
        }
    }

    /// Sets the motors from one action, as `apply_action`: the sign picks
    /// the target speed, the magnitude (clipped to 1) the torque bound; 0
    /// leaves the joint free.
    pub fn apply_action(&self, world: &mut PhysicsWorld, action: &[f32; 4]) {
        for (k, (&a, joint)) in action.iter().zip(&self.joints).enumerate() {
            let speed = if k % 2 == 0 { SPEED_HIP } else { SPEED_KNEE };
            let a = f64::from(a);
            let sign = if a > 0.0 {
                1.0
            } else if a < 0.0 {
                -1.0
            } else {
                0.0
            };
            let torque = MOTORS_TORQUE * a.abs().clamp(0.0, 1.0);
            if let Some(j) = world.impulse_joints.get_mut(joint.handle, true) {
                j.data
                    .set_motor_velocity(JointAxis::AngX, (speed * sign) as f32, MOTOR_DAMPING)
                    .set_motor_max_force(JointAxis::AngX, torque as f32);
            }
        }
    }

    /// Joint k's angle, `bodyB.angle - bodyA.angle - referenceAngle`.
    pub fn joint_angle(&self, world: &PhysicsWorld, k: usize) -> f64 {
        let j = &self.joints[k];
        let a = f64::from(world.bodies[j.body_a].rotation().angle());
        let b = f64::from(world.bodies[j.body_b].rotation().angle());
        wrap(b - a - j.reference_angle)
    }

    /// Joint k's speed, `bodyB.angularVelocity - bodyA.angularVelocity`.
    pub fn joint_speed(&self, world: &PhysicsWorld, k: usize) -> f64 {
        let j = &self.joints[k];
        f64::from(world.bodies[j.body_b].angvel()) - f64::from(world.bodies[j.body_a].angvel())
    }

    /// Removes the walker's bodies (their colliders and joints go with them).
    /// The hull, then each side's upper and lower leg (creation order).
    pub fn bodies(&self) -> [RigidBodyHandle; 5] {
        let [a, b, c, d] = self.legs;
        [self.hull, a, b, c, d]
    }

    pub fn destroy(&self, world: &mut PhysicsWorld) {
        for body in self.bodies() {
            world.remove_body(body);
        }
    }
}
