//! What the RSSM test files share.

use nn::{Tape, Tensor};
use rand::Rng;
use rssm::{Rssm, State};

/// `(posterior, prior)` at every step of `m.obs_step` applied one step at a time from the
/// initial state: what `Rssm::observe` on the same inputs and generator must reproduce.
///
/// # Shapes
/// `embed: [T, B, E]`, `actions: [T, B, A]`, time-major.
pub fn obs_steps<'t>(
    m: &Rssm,
    tape: &'t Tape<'t>,
    embed: &Tensor,
    actions: &Tensor,
    rng: &mut impl Rng,
) -> Vec<(State<'t>, State<'t>)> {
    let (t_len, b) = (embed.dims()[0], embed.dims()[1]);
    let row = |x: &Tensor, t: usize| {
        let w = x.dims()[2];
        tape.constant(Tensor::from_slice(
            &x.data()[t * b * w..(t + 1) * b * w],
            [b, w],
        ))
    };
    let mut state = m.initial(tape, b);
    (0..t_len)
        .map(|t| {
            let (post, prior) = m.obs_step(&state, row(actions, t), row(embed, t), rng);
            state = post;
            (post, prior)
        })
        .collect()
}
