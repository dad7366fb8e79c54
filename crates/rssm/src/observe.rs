//! `observe`: the posterior over a whole sequence (DreamerV1's `RSSM.observe`), with the
//! embedding half of `obs1` computed for all steps in one matrix product:
//! `obs1([deter, embed]) = deter·W_dᵀ + (embed·W_eᵀ + b)`, `W = [W_d | W_e]` (same parameters).

use divergence::DivLoss;
use nn::{concat_rows, Var};
use rand::Rng;

use crate::{Latent, Rssm, State};

/// The states of one observed sequence, time-major.
pub struct Observed<'t> {
    /// Posterior states, one per step, each `[B, ..]`.
    pub post: Vec<State<'t>>,
    /// Prior states, one per step.
    pub prior: Vec<State<'t>>,
}

fn stack<'t>(states: &[State<'t>], f: impl Fn(&State<'t>) -> Var<'t>) -> Var<'t> {
    concat_rows(&states.iter().map(f).collect::<Vec<_>>())
}

impl<'t> Observed<'t> {
    /// The posterior features `[T·B, S + D]`, time-major (row `t·B + b`).
    pub fn features(&self) -> Var<'t> {
        stack(&self.post, |s| s.feature())
    }

    /// Every posterior state as one batch of `T·B` rows: the starts of imagination.
    pub fn flatten(&self) -> State<'t> {
        State {
            deter: stack(&self.post, |s| s.deter),
            stoch: stack(&self.post, |s| s.stoch),
            dist: Self::dist(&self.post),
        }
    }

    /// The last posterior state, to continue observing.
    pub fn last(&self) -> State<'t> {
        *self.post.last().expect("at least one step")
    }

    fn dist(states: &[State<'t>]) -> Latent<'t> {
        Latent::stack(&states.iter().map(|s| s.dist).collect::<Vec<_>>())
    }
}

impl Rssm {
    /// The posterior and prior at every step of a sequence.
    ///
    /// `actions[t]` is the action that led to observation `t` (`a_{t−1}` in the paper's notation;
    /// DreamerV1 stores it with the observation, zeros at the first step).
    ///
    /// # Shapes
    /// `embed: [T, B, E]`, `actions: [T, B, A]`, `start` `[B, ..]` (zeros if `None`).
    ///
    /// # Panics
    /// If the shapes disagree with the config or with each other.
    #[track_caller]
    pub fn observe<'t>(
        &self,
        embed: Var<'t>,
        actions: Var<'t>,
        start: Option<State<'t>>,
        rng: &mut impl Rng,
    ) -> Observed<'t> {
        let c = &self.config;
        let (ed, ad) = (embed.dims(), actions.dims());
        assert!(
            ed.len() == 3
                && ad.len() == 3
                && ed[..2] == ad[..2]
                && ed[2] == c.embed
                && ad[2] == c.action,
            "Rssm::observe: embed {ed:?} and actions {ad:?} for embed {} action {}",
            c.embed,
            c.action
        );
        let (t_len, b) = (ed[0], ed[1]);
        let tape = embed.tape();
        let w = tape.param(self.obs1.weight);
        let (w_d, w_e) = (w.slice_last(0, c.deter), w.slice_last(c.deter, c.embed));
        let e_proj = embed
            .reshape([t_len * b, c.embed])
            .linear(w_e, self.obs1.bias.map(|id| tape.param(id)));
        let actions = actions.reshape([t_len * b, c.action]);
        let mut state = start.unwrap_or_else(|| self.initial(tape, b));
        let (mut post, mut prior) = (Vec::with_capacity(t_len), Vec::with_capacity(t_len));
        for t in 0..t_len {
            let deter = self.deter_step(&state, actions.slice_rows(t * b, b));
            let p = self.prior_from(deter, &self.noise(b, rng));
            let pre = deter.linear(w_d, None) + e_proj.slice_rows(t * b, b);
            state = self.posterior_from(pre, deter, &self.noise(b, rng));
            post.push(state);
            prior.push(p);
        }
        Observed { post, prior }
    }

    /// The configured divergence between every posterior and prior of `obs`, with free nats and
    /// scale applied to the mean over batch and time.
    pub fn divergence_loss<'t>(&self, obs: &Observed<'t>) -> DivLoss<'t> {
        self.divergence(&Observed::dist(&obs.post), &Observed::dist(&obs.prior))
    }
}
