//! Target networks: a second copy of some parameters that trails the trained ones, by hard copies
//! or Polyak averaging (the target critics of SAC, D4PG and MPO; Dreamer's slow critic).

use crate::{ParamId, ParamStore};

/// Pairs of `(online, target)` parameters in one store; only the online ones are trained.
#[derive(Clone, Debug)]
pub struct Target {
    /// `(online, target)` pairs.
    pairs: Vec<(ParamId, ParamId)>,
}

impl Target {
    /// Pairs every parameter named `{prefix}/…` with `target/{prefix}/…`, which the caller has
    /// registered (build the target network with the same builder under `target/{prefix}`),
    /// and copies the online values over.
    ///
    /// # Panics
    /// If a target parameter is missing or has another shape: a programming error.
    pub fn new(store: &mut ParamStore, prefix: &str) -> Self {
        let pairs = store
            .ids_with_prefix(&format!("{prefix}/"))
            .into_iter()
            .map(|online| {
                let name = format!("target/{}", store.name(online));
                let target = store
                    .id(&name)
                    .unwrap_or_else(|| panic!("target parameter `{name}` not registered"));
                assert_eq!(store.get(online).dims(), store.get(target).dims(), "{name}");
                (online, target)
            })
            .collect();
        let t = Self { pairs };
        t.hard_update(store);
        t
    }

    /// Given `(online, target)` pairs whose targets already hold the online values (a network
    /// registered as a copy of another).
    pub fn from_pairs(pairs: Vec<(ParamId, ParamId)>) -> Self {
        Self { pairs }
    }

    /// target ← online.
    pub fn hard_update(&self, store: &mut ParamStore) {
        for &(online, target) in &self.pairs {
            let v = store.get(online).clone();
            store.set(target, v);
        }
    }

    /// target ← (1 − τ)·target + τ·online, as `target + τ·(online − target)`.
    pub fn soft_update(&self, store: &mut ParamStore, tau: f32) {
        for &(online, target) in &self.pairs {
            let o = store.get(online).clone();
            let t = store.get_mut(target);
            for (t, o) in t.data_mut().iter_mut().zip(o.data()) {
                *t += tau * (o - *t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::panic_message::panic_message;
    use crate::Tensor;

    #[test]
    fn a_target_starts_as_a_copy_and_follows_by_polyak_steps() {
        let mut store = ParamStore::new();
        let w = store.add("q/0/weight", Tensor::from_vec(vec![1.0, 2.0, 3.0], [3]));
        let tw = store.add("target/q/0/weight", Tensor::zeros([3]));
        let t = Target::new(&mut store, "q");
        assert_eq!(store.get(w).data(), store.get(tw).data());
        let before = store.get(tw).clone();
        store.get_mut(w).data_mut()[0] += 1.0;
        t.soft_update(&mut store, 0.25);
        assert!((store.get(tw).data()[0] - before.data()[0] - 0.25).abs() < 1e-6);
        assert_eq!(store.get(tw).data()[1], before.data()[1]);
        t.hard_update(&mut store);
        assert_eq!(store.get(tw).data(), store.get(w).data());
    }

    #[test]
    fn a_missing_target_parameter_is_named() {
        let mut store = ParamStore::new();
        store.add("q/0/weight", Tensor::zeros([2]));
        let message = panic_message(|| Target::new(&mut store, "q"));
        assert_eq!(
            message,
            "target parameter `target/q/0/weight` not registered"
        );
    }

    #[test]
    fn a_target_of_another_shape_is_named() {
        let mut store = ParamStore::new();
        store.add("q/0/weight", Tensor::zeros([2]));
        store.add("target/q/0/weight", Tensor::zeros([3]));
        let message = panic_message(|| Target::new(&mut store, "q"));
        assert!(message.contains("target/q/0/weight"), "{message}");
        assert!(message.contains("left == right"), "{message}");
    }
}
