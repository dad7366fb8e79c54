//! The kinematic bicycle about the rear axle, discretised with forward Euler, and its
//! linearisation about a reference point.
//!
//! State `z = [x, y, v, ψ]` (rear-axle position in m, speed in m/s, heading in rad), input
//! `u = [a, δ]` (acceleration in m/s², front-wheel angle in rad):
//! `ẋ = v cos ψ`, `ẏ = v sin ψ`, `v̇ = a`, `ψ̇ = v tan δ / L`.

/// Number of states.
pub const NX: usize = 4;
/// Number of inputs.
pub const NU: usize = 2;

/// `[x, y, v, ψ]`.
pub type State = [f64; NX];
/// `[a, δ]`.
pub type Input = [f64; NU];

/// The continuous-time derivative `f(z, u)` for wheelbase `l`.
pub fn derivative(z: &State, u: &Input, l: f64) -> State {
    let [_, _, v, psi] = *z;
    let [a, delta] = *u;
    [v * psi.cos(), v * psi.sin(), a, v * delta.tan() / l]
}

/// One forward-Euler step `z + dt f(z, u)`: the nonlinear counterpart of [`Linearisation`].
pub fn step(z: &State, u: &Input, dt: f64, l: f64) -> State {
    let f = derivative(z, u, l);
    std::array::from_fn(|i| z[i] + dt * f[i])
}

/// `z_{k+1} ≈ A z_k + B u_k + c`, exact at the linearisation point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearisation {
    /// `I + dt ∂f/∂z`.
    pub a: [[f64; NX]; NX],
    /// `dt ∂f/∂u`.
    pub b: [[f64; NU]; NX],
    /// `dt (f(z̄, ū) − ∂f/∂z z̄ − ∂f/∂u ū)`.
    pub c: State,
}

/// Linearises [`step`] about `(zbar, ubar)`.
pub fn linearise(zbar: &State, ubar: &Input, dt: f64, l: f64) -> Linearisation {
    let [_, _, v, psi] = *zbar;
    let delta = ubar[1];
    let (s, c) = psi.sin_cos();
    let (tan, cos) = (delta.tan(), delta.cos());
    let mut jz = [[0.0; NX]; NX];
    jz[0][2] = c;
    jz[0][3] = -v * s;
    jz[1][2] = s;
    jz[1][3] = v * c;
    jz[3][2] = tan / l;
    let mut ju = [[0.0; NU]; NX];
    ju[2][0] = 1.0;
    ju[3][1] = v / (l * cos * cos);
    let f = derivative(zbar, ubar, l);
    let mut a = [[0.0; NX]; NX];
    let mut b = [[0.0; NU]; NX];
    let mut off = [0.0; NX];
    for i in 0..NX {
        a[i][i] = 1.0;
        let mut lin = 0.0;
        for j in 0..NX {
            a[i][j] += dt * jz[i][j];
            lin += jz[i][j] * zbar[j];
        }
        for j in 0..NU {
            b[i][j] = dt * ju[i][j];
            lin += ju[i][j] * ubar[j];
        }
        off[i] = dt * (f[i] - lin);
    }
    Linearisation { a, b, c: off }
}

impl Linearisation {
    /// `A z + B u + c`.
    pub fn apply(&self, z: &State, u: &Input) -> State {
        std::array::from_fn(|i| {
            let az: f64 = (0..NX).map(|j| self.a[i][j] * z[j]).sum();
            let bu: f64 = (0..NU).map(|j| self.b[i][j] * u[j]).sum();
            az + bu + self.c[i]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_at_the_point_and_first_order_nearby() {
        let (dt, l) = (0.08, 0.33);
        let (zbar, ubar) = ([1.0, -2.0, 3.0, 0.7], [0.5, 0.2]);
        let lin = linearise(&zbar, &ubar, dt, l);
        let at = lin.apply(&zbar, &ubar);
        let exact = step(&zbar, &ubar, dt, l);
        for i in 0..NX {
            assert!((at[i] - exact[i]).abs() < 1e-12);
        }
        // A perturbation of size h leaves an O(h²) error.
        for h in [1e-2, 1e-3] {
            let z = [zbar[0] + h, zbar[1] - h, zbar[2] + h, zbar[3] + h];
            let u = [ubar[0] - h, ubar[1] + h];
            let (lin_z, exact_z) = (lin.apply(&z, &u), step(&z, &u, dt, l));
            let err = (0..NX)
                .map(|i| (lin_z[i] - exact_z[i]).abs())
                .fold(0.0, f64::max);
            assert!(err < 2.0 * h * h, "{h}: {err}");
        }
    }
}
