//! The slow critic: a copy of the value network that trails it and gives the λ-returns their
//! bootstrap values (DreamerV2: hard-copied every 100 updates; DreamerV3: an EMA with fraction
//! 0.02 every update; DreamerV1 has none).
//!
//! Every `every` value updates: `θ_slow ← (1 − f)·θ_slow + f·θ` (`f = 1` is the hard copy).
//! Its parameters sit in the store under `slow_value/` (saved with the checkpoint, outside every
//! optimiser).

use nn::layers::Mlp;
use nn::optim::Target;
use nn::ParamStore;

/// The slow critic and its schedule.
#[derive(Clone, Debug)]
pub struct SlowValue {
    /// The trailing copy of the value network.
    pub net: Mlp,
    /// Value updates between moves towards the value network.
    pub every: u64,
    /// The fraction `f` of the way moved each time.
    pub fraction: f32,
    /// The `value/…` → `slow_value/…` parameter pairs.
    target: Target,
}

impl SlowValue {
    /// Registers a copy of `value`'s parameters, `value/…` as `slow_value/…`.
    pub fn new(value: &Mlp, every: u64, fraction: f32, store: &mut ParamStore) -> Self {
        let mut net = value.clone();
        let mut pairs = Vec::new();
        for layer in &mut net.layers {
            let ids = std::iter::once(&mut layer.weight).chain(layer.bias.as_mut());
            for id in ids {
                let name = format!("slow_{}", store.name(*id));
                let copy = store.get(*id).clone();
                let slow = store.add(name, copy);
                pairs.push((*id, slow));
                *id = slow;
            }
        }
        SlowValue {
            net,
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
    use crate::networks::dense_head;
    use rand::SeedableRng;

    fn setup() -> (ParamStore, Mlp) {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let value = dense_head("value", 3, 4, 1, 1, &mut store, &mut rng);
        (store, value)
    }

    fn shift(store: &mut ParamStore, value: &Mlp, by: f32) {
        for l in &value.layers {
            for id in std::iter::once(l.weight).chain(l.bias) {
                let t = store.get(id).map(|v| v + by);
                store.set(id, t);
            }
        }
    }

    #[test]
    fn hard_copy_waits_for_its_update_and_ema_moves_a_fraction() {
        let w = |store: &ParamStore, net: &Mlp| store.get(net.layers[1].weight).data()[0];
        let (mut store, value) = setup();
        let hard = SlowValue::new(&value, 100, 1.0, &mut store);
        assert!(store
            .name(hard.net.layers[0].weight)
            .starts_with("slow_value/"));
        let w0 = w(&store, &value);
        assert_eq!(w(&store, &hard.net), w0, "starts as a copy");
        shift(&mut store, &value, 1.0);
        for (updates, want) in [(99, w0), (100, w0 + 1.0)] {
            hard.after_update(updates, &mut store);
            assert!(
                (w(&store, &hard.net) - want).abs() < 1e-6,
                "update {updates}"
            );
        }
        let (mut store, value) = setup();
        let ema = SlowValue::new(&value, 1, 0.25, &mut store);
        shift(&mut store, &value, 1.0);
        ema.after_update(7, &mut store);
        assert!((w(&store, &ema.net) - (w0 + 0.25)).abs() < 1e-6);
    }
}
