//! Adam (Kingma & Ba) with PyTorch's update rule, per-group learning rates and optional L2 weight
//! decay. Several `Adam`s over disjoint parameter groups give separate world-model, actor and
//! critic optimisers.

use std::collections::BTreeMap;

use crate::kernels::simd::widest;
use crate::{Grads, ParamId, ParamStore, Tensor};

/// Hyperparameters of [`Adam`].
#[derive(Clone, Copy, Debug)]
pub struct AdamConfig {
    /// Learning rate. Default 1e-3.
    pub lr: f32,
    /// First-moment decay. Default 0.9.
    pub beta1: f32,
    /// Second-moment decay. Default 0.999.
    pub beta2: f32,
    /// Added to the root of the second moment. Default 1e-8.
    pub eps: f32,
    /// L2 penalty added to the gradient before the moments (PyTorch `Adam(weight_decay=…)`).
    /// Default 0.
    pub weight_decay: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

/// Parameters updated with one learning rate.
#[derive(Clone, Debug)]
pub struct ParamGroup {
    /// The parameters.
    pub ids: Vec<ParamId>,
    /// Their learning rate.
    pub lr: f32,
}

/// Per-parameter state: step count and the two moments.
#[derive(Clone, Debug)]
pub(crate) struct Moments {
    pub(crate) step: u64,
    pub(crate) m: Vec<f32>,
    pub(crate) v: Vec<f32>,
}

/// The Adam optimiser over some parameter groups.
#[derive(Clone, Debug)]
pub struct Adam {
    /// The parameter groups.
    pub groups: Vec<ParamGroup>,
    /// Hyperparameters (its `lr` is the default for [`Adam::new`]'s single group).
    pub config: AdamConfig,
    pub(crate) state: BTreeMap<ParamId, Moments>,
}

impl Adam {
    /// One group of parameters with `config.lr`.
    pub fn new(ids: Vec<ParamId>, config: AdamConfig) -> Self {
        Adam {
            groups: vec![ParamGroup { ids, lr: config.lr }],
            config,
            state: BTreeMap::new(),
        }
    }

    /// Several groups with their own learning rates.
    pub fn with_groups(groups: Vec<ParamGroup>, config: AdamConfig) -> Self {
        Adam {
            groups,
            config,
            state: BTreeMap::new(),
        }
    }

    /// All parameters of all groups.
    pub fn ids(&self) -> Vec<ParamId> {
        self.groups
            .iter()
            .flat_map(|g| g.ids.iter().copied())
            .collect()
    }

    /// Applies one update to every parameter of the groups that has a gradient; parameters
    /// without one are left alone, their step count included (as PyTorch does).
    pub fn step(&mut self, store: &mut ParamStore, grads: &Grads) {
        let c = self.config;
        for group in &self.groups {
            for &id in &group.ids {
                let Some(g) = grads.param(id) else { continue };
                let p = store.get_mut(id);
                assert_eq!(
                    p.numel(),
                    g.numel(),
                    "Adam: gradient {:?} for parameter {:?}",
                    g.shape(),
                    p.shape()
                );
                let st = self.state.entry(id).or_insert_with(|| Moments {
                    step: 0,
                    m: vec![0.0; g.numel()],
                    v: vec![0.0; g.numel()],
                });
                st.step += 1;
                let bc1 = 1.0 - (c.beta1 as f64).powi(st.step as i32);
                let bc2 = 1.0 - (c.beta2 as f64).powi(st.step as i32);
                let step_size = (group.lr as f64 / bc1) as f32;
                let bc2_sqrt = bc2.sqrt() as f32;
                update(p, g, st, c, step_size, bc2_sqrt);
            }
        }
    }

    /// The step count of a parameter (0 before its first update).
    pub fn step_count(&self, id: ParamId) -> u64 {
        self.state.get(&id).map_or(0, |s| s.step)
    }
}

/// Rebuilds one parameter's state (for checkpoint loading).
pub(crate) fn adam_moments(step: u64, m: Vec<f32>, v: Vec<f32>) -> Moments {
    Moments { step, m, v }
}

fn update(
    p: &mut Tensor,
    g: &Tensor,
    st: &mut Moments,
    c: AdamConfig,
    step_size: f32,
    bc2_sqrt: f32,
) {
    // Elementwise, so large parameters are updated in chunks on all threads and every chunk is
    // compiled for the widest vectors; each element's update is the same either way.
    const CHUNK: usize = 1 << 14;
    let (pd, gd) = (p.data_mut(), g.data());
    let run = |w: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]| {
        widest(
            #[inline(always)]
            || adam_slice(w, g, m, v, c, step_size, bc2_sqrt),
        )
    };
    if pd.len() < crate::kernels::par_loop::PAR_MIN || crate::threads::threads() < 2 {
        run(pd, gd, &mut st.m, &mut st.v);
        return;
    }
    use rayon::prelude::*;
    pd.par_chunks_mut(CHUNK)
        .zip(gd.par_chunks(CHUNK))
        .zip(st.m.par_chunks_mut(CHUNK))
        .zip(st.v.par_chunks_mut(CHUNK))
        .for_each(|(((w, g), m), v)| {
            crate::kernels::vzeroupper::clear_upper_state();
            run(w, g, m, v)
        });
}

#[inline(always)]
fn adam_slice(
    w: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    c: AdamConfig,
    step_size: f32,
    bc2_sqrt: f32,
) {
    let params = w.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut());
    // The weight-decay test is hoisted out of the loop so that the loop vectorises.
    let decay = c.weight_decay;
    if decay != 0.0 {
        for (((w, &gr), m), v) in params {
            adam_element(w, gr + decay * *w, m, v, c, step_size, bc2_sqrt);
        }
    } else {
        for (((w, &gr), m), v) in params {
            adam_element(w, gr, m, v, c, step_size, bc2_sqrt);
        }
    }
}

#[inline(always)]
fn adam_element(
    w: &mut f32,
    gr: f32,
    m: &mut f32,
    v: &mut f32,
    c: AdamConfig,
    step_size: f32,
    bc2_sqrt: f32,
) {
    *m = c.beta1 * *m + (1.0 - c.beta1) * gr;
    *v = c.beta2 * *v + (1.0 - c.beta2) * gr * gr;
    *w -= step_size * *m / (v.sqrt() / bc2_sqrt + c.eps);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Tape;

    #[test]
    fn first_step_moves_by_lr_against_gradient_sign() {
        // After one step m̂ = g and v̂ = g², so the update is lr·g/(|g| + ε) ≈ lr·sign(g).
        let mut store = ParamStore::new();
        let a = store.add("a", Tensor::from_vec(vec![1.0, -2.0], [2]));
        let b = store.add("b", Tensor::from_vec(vec![5.0], [1]));
        let mut opt = Adam::with_groups(
            vec![
                ParamGroup {
                    ids: vec![a],
                    lr: 0.1,
                },
                ParamGroup {
                    ids: vec![b],
                    lr: 0.01,
                },
            ],
            AdamConfig::default(),
        );
        let grads = {
            let t = Tape::new(&store);
            let loss = t.param(a).square().sum() + t.param(b).scale(3.0).sum();
            t.backward(loss).unwrap()
        };
        opt.step(&mut store, &grads);
        let pa = store.get(a).data();
        assert!((pa[0] - 0.9).abs() < 1e-6 && (pa[1] + 1.9).abs() < 1e-6);
        assert!((store.get(b).data()[0] - 4.99).abs() < 1e-6);
        assert_eq!(opt.step_count(a), 1);
    }

    #[test]
    fn disjoint_optimisers_leave_each_other_alone() {
        let mut store = ParamStore::new();
        let a = store.add("actor/w", Tensor::from_vec(vec![1.0], [1]));
        let b = store.add("critic/w", Tensor::from_vec(vec![1.0], [1]));
        let mut actor = Adam::new(store.ids_with_prefix("actor/"), AdamConfig::default());
        let grads = {
            let t = Tape::new(&store);
            t.backward((t.param(a) * t.param(b)).sum()).unwrap()
        };
        actor.step(&mut store, &grads);
        assert!(store.get(a).data()[0] < 1.0);
        assert_eq!(store.get(b).data()[0], 1.0);
    }
}
