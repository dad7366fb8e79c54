//! The MPC quadratic programme in Clarabel's form: minimise `½ xᵀPx + qᵀx` subject to
//! `Ax + s = b`, `s ∈ {0}^{n_eq} × ℝ₊^{n_ineq}`.
//!
//! The decision vector is `x = [z_0 … z_N, u_0 … u_{N−1}, σ_1 … σ_N]`: states, inputs and one
//! track-width slack per predicted state. Rows of `A` are the equalities first (`z_0` fixed to
//! the measurement, then the linearised dynamics), then the inequalities `Gx ≤ h` (steering and
//! acceleration bounds, steering-rate bounds including the step from the measured wheel angle,
//! speed bounds, soft track half-planes, `σ ≥ 0`). `P` holds only its upper triangle, as
//! Clarabel reads no more.

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT::{self, NonnegativeConeT, ZeroConeT};

use super::model::{Input, Linearisation, State, NU, NX};
use super::{MpcBounds, MpcWeights};

/// What the QP tracks at one stage of the horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageReference {
    /// Centreline point (m).
    pub point: [f64; 2],
    /// Centreline heading there (rad), already unwrapped to within π of the predicted heading.
    pub heading: f64,
    /// Target speed (m/s).
    pub speed: f64,
    /// Wheel angle that drives the centreline's curvature, `atan(L κ)` (rad).
    pub steer: f64,
    /// Free width to the left, minus the car margin (m); may be negative where the track is
    /// narrower than the margin, which the slack then absorbs.
    pub width_left: f64,
    /// Free width to the right, minus the car margin (m).
    pub width_right: f64,
}

/// One QP: the linearised dynamics and references over a horizon of `N = lin.len()` steps.
#[derive(Clone, Copy, Debug)]
pub struct MpcProblem<'a> {
    /// The measured state `z_0`.
    pub z0: State,
    /// The measured front-wheel angle (rad), the start of the steering-rate bound.
    pub steer0: f64,
    /// `N` linearisations, step `k` maps `(z_k, u_k)` to `z_{k+1}`.
    pub lin: &'a [Linearisation],
    /// `N + 1` stage references (index 0 only sets the steering reference of `u_0`).
    pub refs: &'a [StageReference],
    /// Cost weights.
    pub weights: &'a MpcWeights,
    /// The controller's bounds.
    pub bounds: &'a MpcBounds,
    /// The car's steering limit, `|δ| ≤ max_steer` (rad).
    pub max_steer: f64,
    /// The car's steering rate limit, `|δ_{k+1} − δ_k| ≤ max_steer_rate · dt` (rad/s), also from
    /// the measured angle.
    pub max_steer_rate: f64,
    /// Step length (s).
    pub dt: f64,
}

/// The matrices and cones of one QP, ready for `DefaultSolver::new`.
#[derive(Clone, Debug)]
pub struct QpData {
    /// Upper triangle of the cost Hessian.
    pub p: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix.
    pub a: CscMatrix<f64>,
    /// Constraint right-hand side.
    pub b: Vec<f64>,
    /// `[ZeroConeT(n_eq), NonnegativeConeT(n_ineq)]`.
    pub cones: Vec<SupportedConeT<f64>>,
}

/// Where each variable sits in `x`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Horizon `N`.
    pub horizon: usize,
}

impl Layout {
    /// Index of state component `i` of `z_k`, `k ∈ 0..=N`.
    pub fn z(&self, k: usize, i: usize) -> usize {
        k * NX + i
    }
    /// Index of input component `j` of `u_k`, `k ∈ 0..N`.
    pub fn u(&self, k: usize, j: usize) -> usize {
        (self.horizon + 1) * NX + k * NU + j
    }
    /// Index of the slack `σ_k`, `k ∈ 1..=N`.
    pub fn slack(&self, k: usize) -> usize {
        (self.horizon + 1) * NX + self.horizon * NU + k - 1
    }
    /// Number of variables.
    pub fn n(&self) -> usize {
        (self.horizon + 1) * NX + self.horizon * NU + self.horizon
    }
    /// States `z_0 … z_N` of a solution.
    pub fn states(&self, x: &[f64]) -> Vec<State> {
        (0..=self.horizon)
            .map(|k| std::array::from_fn(|i| x[self.z(k, i)]))
            .collect()
    }
    /// Inputs `u_0 … u_{N−1}` of a solution.
    pub fn inputs(&self, x: &[f64]) -> Vec<Input> {
        (0..self.horizon)
            .map(|k| std::array::from_fn(|j| x[self.u(k, j)]))
            .collect()
    }
}

/// Triplets of a sparse matrix under construction (repeated entries add up).
#[derive(Default)]
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, r: usize, c: usize, v: f64) {
        if v != 0.0 {
            self.rows.push(r);
            self.cols.push(c);
            self.vals.push(v);
        }
    }
    fn into_csc(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

/// The cost: `w (Σ cᵢ x_{jᵢ} − r)²` terms added to the upper triangle of `P` (with the factor 2
/// of `½ xᵀPx`) and to `q`.
struct Cost {
    p: Triplets,
    q: Vec<f64>,
}

impl Cost {
    fn square(&mut self, w: f64, terms: &[(usize, f64)], r: f64) {
        if w == 0.0 {
            return;
        }
        for &(i, ci) in terms {
            self.q[i] -= 2.0 * w * r * ci;
            for &(j, cj) in terms {
                if i <= j {
                    self.p.push(i, j, 2.0 * w * ci * cj);
                }
            }
        }
    }
}

/// Inequality rows `g · x ≤ h`, numbered after the equalities.
struct Inequalities {
    a: Triplets,
    b: Vec<f64>,
    first_row: usize,
}

impl Inequalities {
    fn row(&mut self, terms: &[(usize, f64)], h: f64) {
        let r = self.first_row + self.b.len();
        for &(j, v) in terms {
            self.a.push(r, j, v);
        }
        self.b.push(h);
    }
}

/// Assembles the QP of `pb` (see the module docs).
///
/// # Panics
/// If `pb.refs.len() != pb.lin.len() + 1`.
#[track_caller]
pub fn build(pb: &MpcProblem) -> QpData {
    let n_h = pb.lin.len();
    assert_eq!(pb.refs.len(), n_h + 1, "one reference per stage 0..=N");
    let lay = Layout { horizon: n_h };
    let (w, bd) = (pb.weights, pb.bounds);

    // Cost.
    let mut cost = Cost {
        p: Triplets::default(),
        q: vec![0.0; lay.n()],
    };
    for k in 1..=n_h {
        let r = &pb.refs[k];
        let scale = if k == n_h { w.terminal } else { 1.0 };
        let (sin, cos) = r.heading.sin_cos();
        let (x, y) = (lay.z(k, 0), lay.z(k, 1));
        // Lateral and longitudinal errors: the position error in the centreline's frame.
        let lat = [(x, -sin), (y, cos)];
        cost.square(
            scale * w.lateral,
            &lat,
            -sin * r.point[0] + cos * r.point[1],
        );
        let lon = [(x, cos), (y, sin)];
        cost.square(
            scale * w.longitudinal,
            &lon,
            cos * r.point[0] + sin * r.point[1],
        );
        cost.square(scale * w.speed, &[(lay.z(k, 2), 1.0)], r.speed);
        cost.square(scale * w.heading, &[(lay.z(k, 3), 1.0)], r.heading);
        let s = lay.slack(k);
        cost.square(w.slack_quadratic, &[(s, 1.0)], 0.0);
        cost.q[s] += w.slack_linear;
    }
    for k in 0..n_h {
        cost.square(w.accel, &[(lay.u(k, 0), 1.0)], 0.0);
        cost.square(w.steer, &[(lay.u(k, 1), 1.0)], pb.refs[k].steer);
        if k + 1 < n_h {
            cost.square(
                w.accel_change,
                &[(lay.u(k + 1, 0), 1.0), (lay.u(k, 0), -1.0)],
                0.0,
            );
            cost.square(
                w.steer_change,
                &[(lay.u(k + 1, 1), 1.0), (lay.u(k, 1), -1.0)],
                0.0,
            );
        }
    }
    cost.square(w.steer_change, &[(lay.u(0, 1), 1.0)], pb.steer0);

    // Equalities: z_0 = measurement, z_{k+1} − A_k z_k − B_k u_k = c_k.
    let mut a = Triplets::default();
    let mut b = Vec::with_capacity(NX * (n_h + 1));
    for i in 0..NX {
        a.push(i, lay.z(0, i), 1.0);
        b.push(pb.z0[i]);
    }
    for (k, lin) in pb.lin.iter().enumerate() {
        for i in 0..NX {
            let r = b.len();
            a.push(r, lay.z(k + 1, i), 1.0);
            for j in 0..NX {
                a.push(r, lay.z(k, j), -lin.a[i][j]);
            }
            for j in 0..NU {
                a.push(r, lay.u(k, j), -lin.b[i][j]);
            }
            b.push(lin.c[i]);
        }
    }
    let n_eq = b.len();

    // Inequalities.
    let mut g = Inequalities {
        a,
        b: Vec::new(),
        first_row: n_eq,
    };
    let rate = pb.max_steer_rate * pb.dt;
    for k in 0..n_h {
        let (acc, steer) = (lay.u(k, 0), lay.u(k, 1));
        g.row(&[(steer, 1.0)], pb.max_steer);
        g.row(&[(steer, -1.0)], pb.max_steer);
        g.row(&[(acc, 1.0)], bd.max_accel);
        g.row(&[(acc, -1.0)], bd.max_brake);
        if k == 0 {
            g.row(&[(steer, 1.0)], pb.steer0 + rate);
            g.row(&[(steer, -1.0)], rate - pb.steer0);
        } else {
            let prev = lay.u(k - 1, 1);
            g.row(&[(steer, 1.0), (prev, -1.0)], rate);
            g.row(&[(steer, -1.0), (prev, 1.0)], rate);
        }
    }
    for k in 1..=n_h {
        let r = &pb.refs[k];
        let v = lay.z(k, 2);
        g.row(&[(v, 1.0)], bd.max_speed);
        g.row(&[(v, -1.0)], -bd.min_speed);
        // Lateral offset e = nᵀ(p − r) with the left normal n: −w_r ≤ e ≤ w_l, softened by σ.
        let (sin, cos) = r.heading.sin_cos();
        let (x, y, s) = (lay.z(k, 0), lay.z(k, 1), lay.slack(k));
        let nr = -sin * r.point[0] + cos * r.point[1];
        g.row(&[(x, -sin), (y, cos), (s, -1.0)], r.width_left + nr);
        g.row(&[(x, sin), (y, -cos), (s, -1.0)], r.width_right - nr);
        g.row(&[(s, -1.0)], 0.0);
    }
    let n_ineq = g.b.len();
    b.extend(g.b);
    QpData {
        p: cost.p.into_csc(lay.n(), lay.n()),
        q: cost.q,
        a: g.a.into_csc(n_eq + n_ineq, lay.n()),
        b,
        cones: vec![ZeroConeT(n_eq), NonnegativeConeT(n_ineq)],
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::linearise;
    use super::*;

    #[test]
    fn dimensions_and_upper_triangle() {
        let n_h = 15;
        let z: State = [0.0, 0.0, 2.0, 0.0];
        let lin = vec![linearise(&z, &[0.0, 0.0], 0.06, 0.33); n_h];
        let r = StageReference {
            point: [0.0, 0.0],
            heading: 0.0,
            speed: 2.0,
            steer: 0.0,
            width_left: 0.5,
            width_right: 0.5,
        };
        let refs = vec![r; n_h + 1];
        let (w, b) = (MpcWeights::default(), MpcBounds::default());
        let pb = MpcProblem {
            z0: z,
            steer0: 0.0,
            lin: &lin,
            refs: &refs,
            weights: &w,
            bounds: &b,
            max_steer: 0.4,
            max_steer_rate: 3.0,
            dt: 0.06,
        };
        let data = build(&pb);
        let lay = Layout { horizon: n_h };
        assert_eq!(lay.n(), 109);
        assert_eq!((data.a.m, data.a.n), (64 + 165, 109));
        assert_eq!(data.b.len(), 64 + 165);
        assert_eq!(data.cones, vec![ZeroConeT(64), NonnegativeConeT(165)]);
        // Only the upper triangle of P is stored.
        for col in 0..data.p.n {
            for idx in data.p.colptr[col]..data.p.colptr[col + 1] {
                assert!(data.p.rowval[idx] <= col);
            }
        }
    }
}
