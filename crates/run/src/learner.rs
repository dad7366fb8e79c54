//! What a checkpoint holds of a learner: its parameters and its optimisers, by name. One
//! implementation of [`Learner`] gives save, load, the weights-only load of evaluation and the
//! finite check of resume.

use std::path::Path;

use nn::optim::Adam;
use nn::ParamStore;

use crate::checkpoint::WEIGHTS;
use crate::RunError;

/// A learner's checkpointed tensors. Optimiser moments are saved as `{name}/m/…` and
/// `{name}/v/…` beside the parameters in `weights.safetensors`, which PyTorch opens.
pub trait Learner {
    /// The parameters.
    fn params(&self) -> &ParamStore;

    /// The optimisers, each with the name its moments are saved under.
    fn optimisers(&self) -> Vec<(&'static str, &Adam)>;

    /// The parameters and the optimisers, to load into.
    fn params_and_optimisers_mut(&mut self) -> (&mut ParamStore, Vec<(&'static str, &mut Adam)>);

    /// Writes the parameters and the optimisers' moments to `dir/weights.safetensors`.
    ///
    /// # Errors
    /// [`RunError::Nn`] for a failed write.
    fn save_weights(&self, dir: &Path) -> Result<(), RunError> {
        nn::checkpoint::save(&dir.join(WEIGHTS), self.params(), &self.optimisers())?;
        Ok(())
    }

    /// Reads `dir/weights.safetensors`: every parameter, and with `with_optimisers` every
    /// optimiser's moments.
    ///
    /// # Errors
    /// [`RunError::Checkpoint`] naming the file for a tensor of another shape than the
    /// learner's; [`RunError::Nn`] for an unreadable file or a missing tensor.
    fn load_weights(&mut self, dir: &Path, with_optimisers: bool) -> Result<(), RunError> {
        let path = dir.join(WEIGHTS);
        let (store, mut opts) = self.params_and_optimisers_mut();
        let loaded = if with_optimisers {
            nn::checkpoint::load(&path, store, &mut opts)
        } else {
            nn::checkpoint::load(&path, store, &mut [])
        };
        loaded.map_err(|e| weights_error(&path, e))
    }

    /// The first parameter holding a NaN or an infinity, by name: a checkpoint written after
    /// the run diverged, which resume passes over.
    fn non_finite_param(&self) -> Option<String> {
        let store = self.params();
        store
            .ids()
            .into_iter()
            .find(|&id| store.get(id).data().iter().any(|v| !v.is_finite()))
            .map(|id| store.name(id).to_string())
    }
}

/// Implements [`Learner`] for `$ty` from its parameter store field and its optimiser fields; each
/// optimiser's moments are saved under the field's name:
///
/// ```ignore
/// run::impl_learner!(Sac, store, [actor_opt, q_opt, alpha_opt]);
/// ```
#[macro_export]
macro_rules! impl_learner {
    ($ty:ty, $store:ident, [$($opt:ident),* $(,)?]) => {
        impl $crate::Learner for $ty {
            fn params(&self) -> &$crate::__nn::ParamStore {
                &self.$store
            }

            fn optimisers(&self) -> Vec<(&'static str, &$crate::__nn::optim::Adam)> {
                vec![$((stringify!($opt), &self.$opt)),*]
            }

            fn params_and_optimisers_mut(
                &mut self,
            ) -> (
                &mut $crate::__nn::ParamStore,
                Vec<(&'static str, &mut $crate::__nn::optim::Adam)>,
            ) {
                (&mut self.$store, vec![$((stringify!($opt), &mut self.$opt)),*])
            }
        }
    };
}

/// A weights file's error: a tensor of another shape than the learner's names the file.
pub fn weights_error(path: &Path, e: nn::NnError) -> RunError {
    match e {
        nn::NnError::ShapeMismatch { .. } => {
            RunError::Checkpoint(format!("{}: {e}", path.display()))
        }
        other => other.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::optim::AdamConfig;
    use nn::{Tape, Tensor};

    struct Two {
        store: ParamStore,
        fast: Adam,
        slow: Adam,
    }

    crate::impl_learner!(Two, store, [fast, slow]);

    fn two(value: f32) -> Two {
        let mut store = ParamStore::new();
        let a = store.add("a/w", Tensor::from_vec(vec![value; 6], [2, 3]));
        let b = store.add("b/w", Tensor::from_vec(vec![-value; 2], [2]));
        Two {
            fast: Adam::new(vec![a], AdamConfig::default()),
            slow: Adam::new(vec![b], AdamConfig::default()),
            store,
        }
    }

    #[test]
    fn weights_and_named_optimisers_round_trip_and_shapes_are_checked() {
        let dir = std::env::temp_dir().join(format!("run-learner-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut saved = two(0.5);
        let ids = saved.store.ids();
        let g = {
            let t = Tape::new(&saved.store);
            let loss = t.param(ids[0]).square().sum() + t.param(ids[1]).square().sum();
            t.backward(loss).unwrap()
        };
        saved.fast.step(&mut saved.store, &g);
        saved.slow.step(&mut saved.store, &g);
        saved.save_weights(&dir).unwrap();
        let mut back = two(0.0);
        back.load_weights(&dir, true).unwrap();
        for &id in &ids {
            assert_eq!(saved.store.get(id).data(), back.store.get(id).data());
        }
        assert_eq!(back.fast.step_count(ids[0]), 1);
        assert_eq!(back.slow.step_count(ids[1]), 1);
        let mut weights_only = two(0.0);
        weights_only.load_weights(&dir, false).unwrap();
        assert_eq!(weights_only.fast.step_count(ids[0]), 0);
        assert!(back.non_finite_param().is_none());
        back.store
            .set(ids[1], Tensor::from_vec(vec![f32::NAN, 0.0], [2]));
        assert_eq!(back.non_finite_param().as_deref(), Some("b/w"));

        let mut other = Two {
            store: {
                let mut s = ParamStore::new();
                s.add("a/w", Tensor::from_vec(vec![0.0; 4], [4]));
                s.add("b/w", Tensor::from_vec(vec![0.0; 2], [2]));
                s
            },
            fast: Adam::new(vec![], AdamConfig::default()),
            slow: Adam::new(vec![], AdamConfig::default()),
        };
        let e = other.load_weights(&dir, false).unwrap_err().to_string();
        assert!(
            e.contains("weights.safetensors") && e.contains("a/w"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
