//! The slow critic: a copy of the value network that trails it and gives the λ-returns their
//! bootstrap values (DreamerV2: hard-copied every 100 updates; DreamerV3: an EMA with fraction
//! 0.02 every update; DreamerV1 has none).
//!
//! Every `every` value updates: `θ_slow ← (1 − f)·θ_slow + f·θ` (`f = 1` is the hard copy).
//! DreamerV2 bootstraps the λ-returns from it; DreamerV3 bootstraps from the value being trained
//! and instead regularises that value towards the slow critic's prediction.
//! Its parameters sit in the store under `slow_value/` (saved with the checkpoint, outside every
//! optimiser).

use nn::optim::Target;
use nn::ParamStore;

use crate::scalar_head::ScalarHead;

/// The slow critic and its schedule.
#[derive(Clone, Debug)]
pub struct SlowValue {
    /// The trailing copy of the value head.
    pub head: ScalarHead,
    /// Value updates between moves towards the value network.
    pub every: u64,
    /// The fraction `f` of the way moved each time.
    pub fraction: f32,
    /// The `value/…` → `slow_value/…` parameter pairs.
    target: Target,
}

impl SlowValue {
    /// Registers a copy of `value`'s parameters, `value/…` as `slow_value/…`.
    pub fn new(value: &ScalarHead, every: u64, fraction: f32, store: &mut ParamStore) -> Self {
        let mut head = value.clone();
        let mut pairs = Vec::new();
        for id in head.net.param_ids_mut() {
            let name = format!("slow_{}", store.name(*id));
            let copy = store.get(*id).clone();
            let slow = store.add(name, copy);
            pairs.push((*id, slow));
            *id = slow;
        }
        SlowValue {
            head,
            every,
            fraction,
            target: Target::from_pairs(pairs),
        }
    }

    /// After the `updates`-th value update: moves towards the value network when `updates` is a
    /// multiple of `every`.
    pub fn after_update(&self, updates: u64, store: &mut ParamStore) {
        if updates.is_multiple_of(self.every) {
            self.target.soft_update(store, self.fraction);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HeadsConfig, ScalarDist};
    use rand::SeedableRng;

    fn setup() -> (ParamStore, ScalarHead) {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let style = HeadsConfig::default();
        let value = ScalarHead::new(
            "value",
            (3, 4, 1),
            ScalarDist::Normal,
            &style,
            &mut store,
            &mut rng,
        );
        (store, value)
    }

    fn shift(store: &mut ParamStore, value: &ScalarHead, by: f32) {
        for id in value.clone().net.param_ids_mut() {
            let t = store.get(*id).map(|v| v + by);
            store.set(*id, t);
        }
    }

    #[test]
    fn hard_copy_waits_for_its_update_and_ema_moves_a_fraction() {
        let w = |store: &ParamStore, h: &ScalarHead| store.get(h.net.layers[1].weight).data()[0];
        let (mut store, value) = setup();
        let hard = SlowValue::new(&value, 100, 1.0, &mut store);
        assert!(store
            .name(hard.head.net.layers[0].weight)
            .starts_with("slow_value/"));
        let w0 = w(&store, &value);
        assert_eq!(w(&store, &hard.head), w0, "starts as a copy");
        shift(&mut store, &value, 1.0);
        for (updates, want) in [(99, w0), (100, w0 + 1.0)] {
            hard.after_update(updates, &mut store);
            assert!(
                (w(&store, &hard.head) - want).abs() < 1e-6,
                "update {updates}"
            );
        }
        let (mut store, value) = setup();
        let ema = SlowValue::new(&value, 1, 0.25, &mut store);
        shift(&mut store, &value, 1.0);
        ema.after_update(7, &mut store);
        assert!((w(&store, &ema.head) - (w0 + 0.25)).abs() < 1e-6);
    }

    #[test]
    fn a_normed_two_hot_critic_is_copied_whole() {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let style = HeadsConfig {
            layer_norm: true,
            ..HeadsConfig::default()
        };
        let value = ScalarHead::new(
            "value",
            (3, 4, 2),
            ScalarDist::TwoHot,
            &style,
            &mut store,
            &mut rng,
        );
        let before = store.numel();
        let slow = SlowValue::new(&value, 1, 0.02, &mut store);
        assert_eq!(store.numel(), 2 * before, "weights, biases and norms");
        assert_eq!(slow.head.bins, value.bins);
    }
}
