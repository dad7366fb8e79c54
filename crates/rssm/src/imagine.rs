//! `imagine`: rolling the prior forward under a policy, DreamerV1's `imagine_ahead`.

use nn::Var;
use rand::Rng;

use crate::{Rssm, State};

impl Rssm {
    /// `horizon` prior steps from `start`; `policy(step, state)` returns the action `[B, A]` to
    /// take in `state`. DreamerV1's actor reads `stop_gradient(state.feature())`; the callback
    /// decides (the action's own reparameterised gradient still flows through the dynamics).
    /// Returns the imagined states, not including `start`.
    pub fn imagine<'t>(
        &self,
        start: &State<'t>,
        horizon: usize,
        mut policy: impl FnMut(usize, &State<'t>) -> Var<'t>,
        rng: &mut impl Rng,
    ) -> Vec<State<'t>> {
        let b = start.deter.dims()[0];
        let mut state = *start;
        let mut out = Vec::with_capacity(horizon);
        for k in 0..horizon {
            let action = policy(k, &state);
            state = self.img_step(&state, action, &self.noise(b, rng));
            out.push(state);
        }
        out
    }
}
