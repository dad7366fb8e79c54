//! The car as a rapier2d rigid body among fixed wall colliders, driven by the single-track model.
//!
//! Each physics step the actuators move (rate-limited steering, velocity-controlled motor), the
//! single-track model turns the tyre forces over the step into a velocity change, that change is
//! applied to the body as an impulse, and rapier integrates the pose and resolves wall contacts.
//! Rapier's collision events on the car's collider report wall hits.

mod dynamics;
mod params;

pub use dynamics::{
    drag, dynamic_derivative, dynamic_step, kinematic_step, motor_accel, steer_servo,
    traction_turn, tyre_lagged, velocity_step, BodyVelocity, GRAVITY,
};
pub use params::{VehicleParams, VehiclePreset};

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec2;
use rapier2d::prelude::*;

use crate::track::Pose;

/// Counts collision-start events that involve the car.
struct CollisionCounter {
    car: ColliderHandle,
    started: AtomicU32,
}

impl EventHandler for CollisionCounter {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if event.started() && (event.collider1() == self.car || event.collider2() == self.car) {
            self.started.fetch_add(1, Ordering::Relaxed);
        }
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

/// The physical state of the car that is not stored in rapier.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorState {
    /// Current front-wheel angle (rad).
    pub steer: f32,
    /// The wheel angle the tyres act on (rad): `steer` behind the tyre lag
    /// ([`VehicleParams::tyre_lag`]), `steer` itself in the kinematic regime.
    pub tyre_steer: f32,
    /// Longitudinal acceleration applied in the last step (m/s²).
    pub accel: f32,
}

/// The rapier world holding the walls and one car.
pub struct Vehicle {
    params: VehicleParams,
    dt: f32,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    pipeline: PhysicsPipeline,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    islands: IslandManager,
    ccd: CCDSolver,
    integration: IntegrationParameters,
    car: RigidBodyHandle,
    events: CollisionCounter,
    actuators: ActuatorState,
}

impl Vehicle {
    /// Builds the world: one fixed body carrying a polyline collider per wall loop, and the car.
    pub fn new(params: VehicleParams, walls: &[Vec<Vec2>], dt: f32, start: Pose) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        for wall in walls.iter().filter(|w| w.len() >= 2) {
            let mut vertices: Vec<Vector> = wall.iter().map(|p| Vector::new(p.x, p.y)).collect();
            vertices.push(vertices[0]);
            colliders.insert_with_parent(
                ColliderBuilder::polyline(vertices, None).friction(0.3),
                ground,
                &mut bodies,
            );
        }
        let car = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose2::new(Vector::new(start.x, start.y), start.yaw))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    params.mass,
                    params.inertia,
                ))
                .can_sleep(false),
        );
        let car_collider = colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.5 * params.length, 0.5 * params.width)
                .translation(Vector::new(params.body_offset, 0.0))
                .density(0.0)
                .friction(0.3)
                .active_events(ActiveEvents::COLLISION_EVENTS),
            car,
            &mut bodies,
        );
        let integration = IntegrationParameters {
            dt,
            ..IntegrationParameters::default()
        };
        Self {
            params,
            dt,
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            pipeline: PhysicsPipeline::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            islands: IslandManager::new(),
            ccd: CCDSolver::new(),
            integration,
            car,
            events: CollisionCounter {
                car: car_collider,
                started: AtomicU32::new(0),
            },
            actuators: ActuatorState::default(),
        }
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Puts the car at `pose`, at rest, with straight wheels.
    pub fn reset(&mut self, pose: Pose) {
        let body = &mut self.bodies[self.car];
        body.set_position(Pose2::new(Vector::new(pose.x, pose.y), pose.yaw), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(0.0, true);
        self.actuators = ActuatorState::default();
        self.events.started.store(0, Ordering::Relaxed);
        // A teleport must not leave stale contacts from the previous episode.
        let settle = IntegrationParameters {
            dt: 0.0,
            ..self.integration
        };
        self.run_pipeline(&settle);
        self.events.started.store(0, Ordering::Relaxed);
    }

    /// The car's pose (centre of gravity).
    pub fn pose(&self) -> Pose {
        let body = &self.bodies[self.car];
        let t = body.translation();
        Pose {
            x: t.x,
            y: t.y,
            yaw: body.rotation().angle(),
        }
    }

    /// The car's velocity in its body frame.
    pub fn body_velocity(&self) -> BodyVelocity {
        let body = &self.bodies[self.car];
        let yaw = body.rotation().angle();
        let (s, c) = yaw.sin_cos();
        let v = body.linvel();
        BodyVelocity {
            vx: c * v.x + s * v.y,
            vy: -s * v.x + c * v.y,
            yaw_rate: body.angvel(),
        }
    }

    /// The actuator state (steering angle, last acceleration).
    pub fn actuators(&self) -> ActuatorState {
        self.actuators
    }

    /// Advances one physics step with `[motor, steering]` commands in `[-1, 1]`.
    ///
    /// Returns the number of wall contacts that started during the step.
    pub fn step(&mut self, motor: f32, steering: f32) -> u32 {
        let p = &self.params;
        let v = self.body_velocity();
        let steer = steer_servo(p, self.actuators.steer, steering, self.dt);
        let tyre_steer = tyre_lagged(p, self.actuators.tyre_steer, steer, v.speed(), self.dt);
        let accel = motor_accel(p, motor, v.vx, self.dt);
        let next = velocity_step(p, v, tyre_steer, accel, self.dt);
        self.actuators = ActuatorState {
            steer,
            tyre_steer,
            accel,
        };

        // Apply the model's velocity change as an impulse so that rapier's contact solver
        // still sees (and can oppose) the tyre forces when the car touches a wall.
        let body = &mut self.bodies[self.car];
        let yaw = body.rotation().angle();
        let (s, c) = yaw.sin_cos();
        let dvx = next.vx - v.vx;
        let dvy = next.vy - v.vy;
        let dv_world = Vector::new(c * dvx - s * dvy, s * dvx + c * dvy);
        body.apply_impulse(dv_world * p.mass, true);
        body.apply_torque_impulse((next.yaw_rate - v.yaw_rate) * p.inertia, true);

        self.events.started.store(0, Ordering::Relaxed);
        let integration = self.integration;
        self.run_pipeline(&integration);
        self.events.started.load(Ordering::Relaxed)
    }

    /// One rapier step with the car's collision events routed to the counter.
    fn run_pipeline(&mut self, integration: &IntegrationParameters) {
        self.pipeline.step(
            Vector::ZERO,
            integration,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &self.events,
        );
    }

    /// Whether the car currently touches a wall.
    pub fn in_contact(&self) -> bool {
        let car_collider = self.events.car;
        self.narrow_phase
            .contact_pairs_with(car_collider)
            .any(|pair| pair.has_any_active_contact())
    }
}
