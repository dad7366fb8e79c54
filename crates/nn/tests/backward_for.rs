//! `Tape::backward_for` gives the same gradients as `backward` for the chosen parameters and
//! computes none for the others, also when the loss flows through them.

use nn::layers::LinearConfig;
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;

#[test]
fn backward_for_matches_backward_on_the_chosen_parameters_only() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut store = ParamStore::new();
    // actor → dynamics → reward: the loss depends on all three, we want only the actor's.
    let actor = LinearConfig::new(3, 4).init(&mut store, "actor", &mut rng);
    let dynamics = LinearConfig::new(4, 4).init(&mut store, "dyn", &mut rng);
    let reward = LinearConfig::new(4, 1).init(&mut store, "reward", &mut rng);
    let x = Tensor::randn([5, 3], 1.0, &mut rng);
    let run = |only: Option<&[nn::ParamId]>| {
        let tape = Tape::new(&store);
        let h = actor.forward(tape.constant(x.clone())).tanh();
        let loss = reward.forward(dynamics.forward(h).elu()).square().mean();
        match only {
            Some(ids) => tape.backward_retain_for(loss, ids).unwrap(),
            None => tape.backward(loss).unwrap(),
        }
    };
    let full = run(None);
    let ids = store.ids_with_prefix("actor");
    let part = run(Some(&ids));
    for &id in &ids {
        let (a, b) = (full.param(id).unwrap(), part.param(id).unwrap());
        assert_eq!(a.data(), b.data(), "{}", store.name(id));
    }
    for id in store
        .ids_with_prefix("dyn")
        .into_iter()
        .chain(store.ids_with_prefix("reward"))
    {
        assert!(full.param(id).is_some());
        assert!(
            part.param(id).is_none(),
            "{} got a gradient",
            store.name(id)
        );
    }
}
