//! Weight initialisers.

use rand::Rng;

use crate::{standard_normal, Tensor};

/// How a weight tensor is initialised.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Init {
    /// Glorot/Xavier uniform as in TF/Keras: `U(−a, a)`, `a = √(6 / (fan_in + fan_out))`.
    #[default]
    GlorotUniform,
    /// A (semi-)orthogonal matrix times `gain`, over the `[rows, fan_in]` view (Keras `Orthogonal`).
    Orthogonal {
        /// Multiplier.
        gain: f32,
    },
    /// PyTorch's default for `nn.Linear`/`nn.Conv2d`: `U(−1/√fan_in, 1/√fan_in)`.
    TorchDefault,
    /// All zeros.
    Zeros,
}

impl Init {
    /// A tensor of `shape` with the given fans.
    pub fn tensor(
        self,
        shape: &[usize],
        fan_in: usize,
        fan_out: usize,
        rng: &mut impl Rng,
    ) -> Tensor {
        match self {
            Init::GlorotUniform => {
                let a = (6.0 / (fan_in + fan_out) as f32).sqrt();
                Tensor::uniform(shape, -a, a, rng)
            }
            Init::TorchDefault => {
                let a = 1.0 / (fan_in as f32).sqrt();
                Tensor::uniform(shape, -a, a, rng)
            }
            Init::Zeros => Tensor::zeros(shape),
            Init::Orthogonal { gain } => {
                let n: usize = shape.iter().product();
                let cols = fan_in.max(1);
                orthogonal(n / cols, cols, gain, rng).reshape(shape)
            }
        }
    }
}

/// A `rows × cols` matrix with orthonormal rows (if `rows ≤ cols`) or columns, by Gram–Schmidt on a
/// Gaussian matrix, times `gain`.
pub fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut impl Rng) -> Tensor {
    let (r, c) = if rows <= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut q: Vec<f64> = (0..r * c).map(|_| standard_normal(rng) as f64).collect();
    for i in 0..r {
        for j in 0..i {
            let dot: f64 = (0..c).map(|k| q[i * c + k] * q[j * c + k]).sum();
            for k in 0..c {
                q[i * c + k] -= dot * q[j * c + k];
            }
        }
        let norm = (0..c)
            .map(|k| q[i * c + k] * q[i * c + k])
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        for k in 0..c {
            q[i * c + k] /= norm;
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for i in 0..r {
        for k in 0..c {
            let v = (q[i * c + k] * gain as f64) as f32;
            if rows <= cols {
                out[i * cols + k] = v;
            } else {
                out[k * cols + i] = v;
            }
        }
    }
    Tensor::from_vec(out, [rows, cols])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn orthogonal_rows_are_orthonormal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        for (r, c) in [(4, 6), (6, 4), (5, 5)] {
            let q = orthogonal(r, c, 1.0, &mut rng);
            let d = q.data();
            let (n, m, stride_i, stride_k) = if r <= c { (r, c, c, 1) } else { (c, r, 1, c) };
            for i in 0..n {
                for j in 0..n {
                    let dot: f32 = (0..m)
                        .map(|k| d[i * stride_i + k * stride_k] * d[j * stride_i + k * stride_k])
                        .sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-5, "{r}x{c} ({i},{j}): {dot}");
                }
            }
        }
    }

    #[test]
    fn glorot_bound_holds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let t = Init::GlorotUniform.tensor(&[30, 20], 20, 30, &mut rng);
        let a = (6.0f32 / 50.0).sqrt();
        assert!(t.data().iter().all(|v| v.abs() <= a));
        assert!(t.data().iter().any(|v| v.abs() > 0.9 * a));
    }
}
