"""The SAC fixture: CleanRL's `sac_continuous_action.py` losses in PyTorch for one fixed batch and
fixed weights (obs dim 5, hidden [8], batch 4), with the standard-normal noise given, so that
crates/model-free/tests/sac_fixture.rs can compare ours term by term.

Run from crates/model-free/tools: `/work/torchvenv/bin/python make_sac_fixture.py`. Writes
tests/fixtures/sac.safetensors. Everything is computed in float64 from the float32 weights.

Saved: the weights under our parameter names (`actor/0/weight`, `critic/1/0/bias`,
`target/critic/2/1/weight`, `log_alpha`, ...), the batch (`obs`, `actions`, `rewards`,
`discounts`, `next_obs`), the noises (`eps_next`, `eps_actor`, `eps_alpha`), and the results:
`next_logp`, `y`, `q_loss`, `actor_loss`, `actor_logp`, `alpha_loss`, and gradients
`grad/q_loss/critic/1/0/weight`, `grad/actor_loss/actor/0/weight`, `grad/alpha_loss/log_alpha`.
"""
import math

import torch
import torch.nn.functional as F

from fixture_io import save

torch.manual_seed(0)
D, H, B, A = 5, 8, 4, 2
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
TARGET_ENTROPY = -2.0


def linear(n_in, n_out):
    """PyTorch's nn.Linear initialisation, as float32 then float64 (exactly representable)."""
    lin = torch.nn.Linear(n_in, n_out)
    return lin.weight.detach().double(), lin.bias.detach().double()


def mlp_params(name, n_in, n_out):
    w0, b0 = linear(n_in, H)
    w1, b1 = linear(H, n_out)
    return {f"{name}/0/weight": w0, f"{name}/0/bias": b0, f"{name}/1/weight": w1, f"{name}/1/bias": b1}


W = {}
W.update(mlp_params("actor", D, 2 * A))
for k in (1, 2):
    W.update(mlp_params(f"critic/{k}", D + A, 1))
    # Targets differ from the online critics, so that the test sees which is used.
    W.update(mlp_params(f"target/critic/{k}", D + A, 1))
W["log_alpha"] = torch.tensor([math.log(0.3)], dtype=torch.float32).double()
for v in W.values():
    v.requires_grad_(True)


def mlp(name, x):
    h = F.relu(F.linear(x, W[f"{name}/0/weight"], W[f"{name}/0/bias"]))
    return F.linear(h, W[f"{name}/1/weight"], W[f"{name}/1/bias"])


def get_action(x, eps):
    """CleanRL's Actor.get_action with given noise and the stable tanh correction."""
    out = mlp("actor", x)
    mean, log_std = out[:, :A], torch.tanh(out[:, A:])
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
    std = log_std.exp()
    u = mean + std * eps
    normal = torch.distributions.Normal(mean, std)
    log_det = 2 * (math.log(2) - u - F.softplus(-2 * u))
    return torch.tanh(u), (normal.log_prob(u) - log_det).sum(1)


def q(name, x, a):
    return mlp(name, torch.cat([x, a], 1)).view(-1)


f32 = lambda t: t.float().double()
obs = f32(torch.randn(B, D))
actions = f32(torch.rand(B, A) * 2 - 1)
rewards = f32(torch.tensor([0.5, -1.0, 0.25, 2.0]))
# Bootstrapped (γ, as at a time limit), crashed (no bootstrap), bootstrapped, bootstrapped.
discounts = f32(torch.tensor([0.99, 0.0, 0.99, 0.99]))
next_obs = f32(torch.randn(B, D))
eps_next, eps_actor, eps_alpha = (f32(torch.randn(B, A)) for _ in range(3))
alpha = W["log_alpha"].exp().detach()

with torch.no_grad():
    next_a, next_logp = get_action(next_obs, eps_next)
    min_next = torch.min(q("target/critic/1", next_obs, next_a), q("target/critic/2", next_obs, next_a))
    y = rewards + discounts * (min_next - alpha * next_logp)

q_loss = F.mse_loss(q("critic/1", obs, actions), y) + F.mse_loss(q("critic/2", obs, actions), y)
(g_q,) = torch.autograd.grad(q_loss, [W["critic/1/0/weight"]])

pi, actor_logp = get_action(obs, eps_actor)
min_pi = torch.min(q("critic/1", obs, pi), q("critic/2", obs, pi))
actor_loss = (alpha * actor_logp - min_pi).mean()
(g_actor,) = torch.autograd.grad(actor_loss, [W["actor/0/weight"]])

with torch.no_grad():
    _, alpha_logp = get_action(obs, eps_alpha)
alpha_loss = (-W["log_alpha"].exp() * (alpha_logp + TARGET_ENTROPY)).mean()
(g_alpha,) = torch.autograd.grad(alpha_loss, [W["log_alpha"]])

out = {k: v.detach() for k, v in W.items()}
out.update(
    obs=obs, actions=actions, rewards=rewards, discounts=discounts, next_obs=next_obs,
    eps_next=eps_next, eps_actor=eps_actor, eps_alpha=eps_alpha,
    next_logp=next_logp, y=y, q_loss=q_loss.detach().view(1), actor_loss=actor_loss.detach().view(1),
    actor_logp=actor_logp.detach(), alpha_loss=alpha_loss.detach().view(1),
)
out["grad/q_loss/critic/1/0/weight"] = g_q
out["grad/actor_loss/actor/0/weight"] = g_actor
out["grad/alpha_loss/log_alpha"] = g_alpha
save("sac", out)
print({k: out[k].tolist() for k in ("y", "q_loss", "actor_loss", "alpha_loss")})
