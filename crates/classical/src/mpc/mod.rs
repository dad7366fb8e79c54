//! Linear time-varying MPC on the kinematic bicycle, solved as a QP with Clarabel every control
//! step.
//!
//! **State-based, not LiDAR-only**: it reads the pose and speed and follows the track's centreline.
//!
//! Each step: (1) the previous plan's inputs, shifted by the time elapsed since it was solved (or,
//! on the first step, inputs that track the reference speed and curvature), are rolled out
//! through the nonlinear [`model`] from the measured rear-axle state; (2) each predicted state is
//! projected onto the centreline, which gives its reference point, heading (unwrapped to within π
//! of the predicted heading), speed (the [`SpeedProfile`](super::SpeedProfile)), the steering
//! that drives the centreline curvature, and the free widths left and right minus a car margin;
//! (3) the model is linearised along the rollout and the [`qp`] is built and solved: cost on the
//! lateral, longitudinal, heading and speed errors, on inputs and input changes; hard bounds on
//! steering angle and rate, acceleration and speed; soft track half-planes with a slack penalty;
//! (4) the first input `(a, δ)` becomes the action, `steering = δ / max_steer`,
//! `motor = a / max_accel` (the motor command is an acceleration request).
//!
//! The car's wheelbase, `l_r`, steering angle and rate limits and full-command acceleration come
//! from its [`VehicleParams`]: the default car, or the environment's with [`Mpc::with_vehicle`].
//!
//! A solve that Clarabel does not report as solved (infeasible, iteration or time limit,
//! numerical error) falls back to the previous plan while it lasts, else to braking with the
//! wheels moving back to straight within the steering rate; [`Mpc::fallbacks`] counts these.
//! [`Mpc::solve_times`] records the time of every step's MPC computation (rollout, projection,
//! linearisation, assembly and solve).

pub mod model;
pub mod qp;

use std::sync::Arc;
use std::time::Instant;

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};
use racing_sim::glam::Vec2;
use racing_sim::vehicle::VehicleParams;
use racing_sim::{Action, Obs, Policy, Track};

use super::path::{rear_axle, wrap_angle, ReferencePath};
use super::SpeedProfileParams;
use model::{Input, Linearisation, State};
use qp::{Layout, MpcProblem, StageReference};

/// Cost weights of the QP (errors in m, rad, m/s; inputs in m/s² and rad).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcWeights {
    /// Lateral error from the centreline (per m²). Default 10.
    pub lateral: f64,
    /// Longitudinal error along the centreline (per m²); the reference point is the projection of
    /// the prediction, so this only regularises. Default 0.5.
    pub longitudinal: f64,
    /// Heading error (per rad²). Default 3.
    pub heading: f64,
    /// Speed error (per (m/s)²). Default 1.
    pub speed: f64,
    /// Factor on the state weights of the last stage. Default 3.
    pub terminal: f64,
    /// Acceleration (per (m/s²)²). Default 0.01.
    pub accel: f64,
    /// Steering away from the centreline-curvature steering (per rad²). Default 1.
    pub steer: f64,
    /// Acceleration change between steps (per (m/s²)²). Default 0.02.
    pub accel_change: f64,
    /// Steering change between steps, including from the measured angle (per rad²). Default 30.
    pub steer_change: f64,
    /// Quadratic penalty on the track-width slack (per m²). Default 1000.
    pub slack_quadratic: f64,
    /// Linear penalty on the track-width slack (per m), so small violations are not cheap.
    /// Default 100.
    pub slack_linear: f64,
}

impl Default for MpcWeights {
    fn default() -> Self {
        Self {
            lateral: 10.0,
            longitudinal: 0.5,
            heading: 3.0,
            speed: 1.0,
            terminal: 3.0,
            accel: 0.01,
            steer: 1.0,
            accel_change: 0.02,
            steer_change: 30.0,
            slack_quadratic: 1000.0,
            slack_linear: 100.0,
        }
    }
}

/// Hard bounds of the QP that the controller chooses. The steering angle and rate bounds are the
/// car's own limits, from its [`VehicleParams`] (see [`qp::MpcProblem`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcBounds {
    /// `a ≤ max_accel` (m/s²). Default 5.
    pub max_accel: f64,
    /// `a ≥ −max_brake` (m/s²). Default 6.
    pub max_brake: f64,
    /// `v ≥ min_speed` (m/s) for the predicted states. Default 0.
    pub min_speed: f64,
    /// `v ≤ max_speed` (m/s) for the predicted states. Default 5.
    pub max_speed: f64,
}

impl Default for MpcBounds {
    fn default() -> Self {
        Self {
            max_accel: 5.0,
            max_brake: 6.0,
            min_speed: 0.0,
            max_speed: 5.0,
        }
    }
}

/// Parameters of the MPC driver.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcParams {
    /// Horizon N (steps). Default 15.
    pub horizon: usize,
    /// Step length of the prediction (s). Default 0.06 (0.9 s horizon).
    pub dt: f64,
    /// Control period of the environment (s), to shift the previous plan. Default 0.03.
    pub control_period: f64,
    /// Distance kept between the rear-axle path and the walls (m): half the default car's width
    /// (0.155) plus room for the body ahead of the axle and for tracking error. Default 0.3.
    pub margin: f64,
    /// QP solves per step; more than one re-linearises about the new solution. Default 1.
    pub iterations: usize,
    /// Clarabel's wall-clock limit per solve (s): an answer later than this counts as a failed
    /// solve and falls back, as it would on the car. Default infinite (no limit): with a limit
    /// the driver's path depends on the machine's load — at 0.025 s Table 5's Austria cell came
    /// out anywhere from 0.3134 to 0.3585 on a busy 2-core machine — while `max_iter` bounds the
    /// work the same way on every machine. Set it to study real-time behaviour, and read
    /// [`Mpc::fallbacks`] and [`Mpc::solve_time_stats`] beside the result.
    pub time_limit: f64,
    /// Clarabel's iteration limit per solve. Default 50.
    pub max_iter: u32,
    /// Cost weights.
    pub weights: MpcWeights,
    /// Hard bounds.
    pub bounds: MpcBounds,
    /// The reference speed profile along the centreline. Default: [`SpeedProfileParams`] with
    /// `lateral_accel` 6.5 m/s² and `max_speed` 5 m/s — faster than the pursuit controllers, as
    /// the QP keeps the car off the walls explicitly.
    pub profile: SpeedProfileParams,
}

impl Default for MpcParams {
    fn default() -> Self {
        Self {
            horizon: 15,
            dt: 0.06,
            control_period: 0.03,
            margin: 0.3,
            iterations: 1,
            time_limit: f64::INFINITY,
            max_iter: 50,
            weights: MpcWeights::default(),
            bounds: MpcBounds::default(),
            profile: SpeedProfileParams {
                lateral_accel: 6.5,
                max_speed: 5.0,
                ..SpeedProfileParams::default()
            },
        }
    }
}

/// A solved plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Predicted states `z_0 … z_N`.
    pub states: Vec<State>,
    /// Inputs `u_0 … u_{N−1}`.
    pub inputs: Vec<Input>,
    /// Control steps since it was solved.
    pub age: usize,
}

/// Median, 99th percentile and maximum of the per-step MPC times.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SolveTimeStats {
    /// Number of steps.
    pub count: usize,
    /// Median (ms).
    pub median_ms: f64,
    /// 99th percentile (ms).
    pub p99_ms: f64,
    /// Maximum (ms).
    pub max_ms: f64,
}

impl SolveTimeStats {
    /// Statistics of `times` (s); `None` if empty.
    pub fn of(times: &[f64]) -> Option<Self> {
        if times.is_empty() {
            return None;
        }
        let mut t = times.to_vec();
        t.sort_by(f64::total_cmp);
        let q = |p: f64| t[((p * (t.len() - 1) as f64).round() as usize).min(t.len() - 1)] * 1e3;
        Some(Self {
            count: t.len(),
            median_ms: q(0.5),
            p99_ms: q(0.99),
            max_ms: q(1.0),
        })
    }
}

/// The MPC driver.
#[derive(Clone, Debug)]
pub struct Mpc {
    params: MpcParams,
    vehicle: VehicleParams,
    path: ReferencePath,
    plan: Option<Plan>,
    fallbacks: u32,
    solve_times: Vec<f64>,
    last_status: Option<SolverStatus>,
}

impl Mpc {
    /// A driver of the default car following `track`'s centreline.
    pub fn new(params: MpcParams, track: Arc<Track>) -> Self {
        let path = ReferencePath::new(track, &params.profile);
        Self {
            params,
            vehicle: VehicleParams::default(),
            path,
            plan: None,
            fallbacks: 0,
            solve_times: Vec::new(),
            last_status: None,
        }
    }

    /// The same driver for the car `vehicle` (its wheelbase, `l_r`, steering limits and
    /// full-command acceleration).
    pub fn with_vehicle(mut self, vehicle: &VehicleParams) -> Self {
        self.vehicle = vehicle.clone();
        self
    }

    /// The parameters.
    pub fn params(&self) -> &MpcParams {
        &self.params
    }

    /// The car driven.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// Wheelbase `L` (m) of the model.
    fn wheelbase(&self) -> f64 {
        self.vehicle.wheelbase() as f64
    }

    /// The car's steering limit `|δ| ≤ max_steer` (rad).
    fn max_steer(&self) -> f64 {
        self.vehicle.max_steer as f64
    }

    /// Steps whose QP failed and fell back, this episode.
    pub fn fallbacks(&self) -> u32 {
        self.fallbacks
    }

    /// Time of every step's MPC computation this episode (s).
    pub fn solve_times(&self) -> &[f64] {
        &self.solve_times
    }

    /// Statistics of [`Mpc::solve_times`].
    pub fn solve_time_stats(&self) -> Option<SolveTimeStats> {
        SolveTimeStats::of(&self.solve_times)
    }

    /// The plan in use (the last successful solve).
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// Clarabel's status of the last solve.
    pub fn last_status(&self) -> Option<SolverStatus> {
        self.last_status
    }

    /// The reference of a state at `p` (rear axle, m) with heading `psi`, projected with `hint`.
    fn stage_reference(&self, p: Vec2, psi: f64, hint: usize) -> (StageReference, usize) {
        let c = self.path.centreline();
        let proj = c.project(p, Some(hint));
        let foot = c.point_at(proj.s);
        let (wl, wr) = c.widths_at(proj.s);
        let heading = psi + wrap_angle(proj.heading - psi as f32) as f64;
        let steer = (self.wheelbase() * c.curvature_at(proj.s) as f64).atan();
        let m = self.params.margin;
        let r = StageReference {
            point: [foot.x as f64, foot.y as f64],
            heading,
            speed: self.path.speed_at(proj.s) as f64,
            steer,
            width_left: wl as f64 - m,
            width_right: wr as f64 - m,
        };
        (r, proj.index)
    }

    /// Rolls `guess` (or, without one, reference-tracking inputs) out from `z0` and builds the
    /// stage references and linearisations along the rollout.
    fn linearise_along(
        &self,
        z0: State,
        hint: usize,
        guess: Option<&[Input]>,
    ) -> (Vec<StageReference>, Vec<Linearisation>) {
        let p = &self.params;
        let (n, dt, l) = (p.horizon, p.dt, self.wheelbase());
        let max_steer = self.max_steer();
        let mut z = z0;
        let mut hint = hint;
        let (mut refs, mut lin) = (Vec::with_capacity(n + 1), Vec::with_capacity(n));
        for k in 0..=n {
            let (r, h) = self.stage_reference(Vec2::new(z[0] as f32, z[1] as f32), z[3], hint);
            hint = h;
            refs.push(r);
            if k == n {
                break;
            }
            let u = match guess {
                Some(g) => g[k],
                None => {
                    let a = ((r.speed - z[2]) / dt).clamp(-p.bounds.max_brake, p.bounds.max_accel);
                    [a, r.steer.clamp(-max_steer, max_steer)]
                }
            };
            lin.push(model::linearise(&z, &u, dt, l));
            z = model::step(&z, &u, dt, l);
        }
        (refs, lin)
    }

    /// The previous plan's inputs at the stages of a plan starting now, if it still has any.
    fn shifted_plan(&self) -> Option<Vec<Input>> {
        let plan = self.plan.as_ref()?;
        let p = &self.params;
        let elapsed = plan.age as f64 * p.control_period;
        if elapsed >= p.horizon as f64 * p.dt {
            return None;
        }
        Some(
            (0..p.horizon)
                .map(|k| {
                    let idx = ((elapsed + k as f64 * p.dt) / p.dt + 1e-9).floor() as usize;
                    plan.inputs[idx.min(plan.inputs.len() - 1)]
                })
                .collect(),
        )
    }

    /// Solves the MPC for `obs`: the input `(a, δ)` to apply, or `None` if the QP failed.
    fn solve(&mut self, obs: &Obs) -> Option<Input> {
        let p = self.params.clone();
        let rear = rear_axle(obs.pose, self.vehicle.lr);
        let hint = self.path.project(rear).index;
        let z0 = [
            rear.x as f64,
            rear.y as f64,
            obs.velocity.speed() as f64,
            obs.pose.yaw as f64,
        ];
        let mut guess = self.shifted_plan();
        let layout = Layout { horizon: p.horizon };
        let settings = DefaultSettings::<f64> {
            verbose: false,
            time_limit: p.time_limit,
            max_iter: p.max_iter,
            ..DefaultSettings::default()
        };
        let mut solved = None;
        for _ in 0..p.iterations.max(1) {
            let (refs, lin) = self.linearise_along(z0, hint, guess.as_deref());
            let problem = MpcProblem {
                z0,
                steer0: obs.steer as f64,
                lin: &lin,
                refs: &refs,
                weights: &p.weights,
                bounds: &p.bounds,
                max_steer: self.max_steer(),
                max_steer_rate: self.vehicle.max_steer_rate as f64,
                dt: p.dt,
            };
            let data = qp::build(&problem);
            let Ok(mut solver) = DefaultSolver::new(
                &data.p,
                &data.q,
                &data.a,
                &data.b,
                &data.cones,
                settings.clone(),
            ) else {
                self.last_status = Some(SolverStatus::NumericalError);
                return None;
            };
            solver.solve();
            let status = solver.solution.status;
            self.last_status = Some(status);
            if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
                return None;
            }
            let inputs = layout.inputs(&solver.solution.x);
            guess = Some(inputs.clone());
            solved = Some(Plan {
                states: layout.states(&solver.solution.x),
                inputs,
                age: 0,
            });
        }
        let plan = solved?;
        let u0 = plan.inputs[0];
        self.plan = Some(plan);
        Some(u0)
    }

    /// The input when the QP failed: the previous plan while it lasts, else brake and straighten
    /// the wheels as fast as the steering rate allows.
    fn fallback(&self, obs: &Obs) -> Input {
        if let Some(u) = self.shifted_plan() {
            return u[0];
        }
        let step = self.vehicle.max_steer_rate as f64 * self.params.control_period;
        let steer = obs.steer as f64;
        [
            -self.params.bounds.max_brake,
            steer - steer.clamp(-step, step),
        ]
    }
}

impl Policy for Mpc {
    fn name(&self) -> &str {
        "mpc"
    }

    fn reset(&mut self) {
        self.path.reset();
        self.plan = None;
        self.fallbacks = 0;
        self.solve_times.clear();
        self.last_status = None;
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let start = Instant::now();
        if let Some(plan) = self.plan.as_mut() {
            plan.age += 1;
        }
        let u = match self.solve(obs) {
            Some(u) => u,
            None => {
                self.fallbacks += 1;
                self.fallback(obs)
            }
        };
        self.solve_times.push(start.elapsed().as_secs_f64());
        let motor = (u[0] / self.vehicle.max_accel as f64).clamp(-1.0, 1.0) as f32;
        let steering = (u[1] / self.max_steer()).clamp(-1.0, 1.0) as f32;
        [motor, steering]
    }
}
