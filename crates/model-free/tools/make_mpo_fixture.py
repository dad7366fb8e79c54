"""Writes tests/fixtures/mpo.safetensors: acme's MPO losses (`acme/tf/losses/mpo.py`, per-dimension
KL constraints and action penalisation on) computed in float64 PyTorch on small fixed inputs, for
crates/model-free/tests/mpo_fixture.rs. Run from this folder:
`/work/torchvenv/bin/python make_mpo_fixture.py`."""
import math

import torch
from torch.distributions import Normal, kl_divergence

from fixture_io import save

B, N, D = 3, 4, 2
EPS, EPS_MEAN, EPS_STD, EPS_PENALTY = 0.1, 0.01, 0.002, 0.001
MPO_FLOAT_EPSILON = 1e-8

g = torch.Generator().manual_seed(7)
f32 = lambda t: t.to(torch.float32)  # the inputs are what the Rust test reads back
inputs = {
    "q": f32(2.0 * torch.randn(B, N, generator=g)),
    "online_mean": f32(0.5 * torch.randn(B, D, generator=g)),
    "online_std": f32(0.2 + torch.rand(B, D, generator=g)),
    "target_mean": f32(0.5 * torch.randn(B, D, generator=g)),
    "target_std": f32(0.2 + torch.rand(B, D, generator=g)),
    # Spread so that some samples lie outside [-1, 1] and the penalty has something to do.
    "actions": f32(1.3 * torch.randn(B, N, D, generator=g)),
    "log_temperature": torch.tensor([0.3]),
    "log_penalty_temperature": torch.tensor([-0.4]),
    "log_alpha_mean": torch.tensor([1.0, -0.5]),
    "log_alpha_std": torch.tensor([2.0, 0.5]),
    "epsilons": torch.tensor([EPS, EPS_MEAN, EPS_STD, EPS_PENALTY]),
}
x = {k: v.to(torch.float64).clone().requires_grad_(True) for k, v in inputs.items()}


def dual(theta):
    return torch.nn.functional.softplus(theta) + MPO_FLOAT_EPSILON


def weights_and_temperature_loss(q, epsilon, temperature):
    """acme's compute_weights_and_temperature_loss with q as [B, N] (samples last)."""
    tempered = q.detach() / temperature
    weights = torch.softmax(tempered, dim=1).detach()
    lse = torch.logsumexp(tempered, dim=1)
    return weights, temperature * (epsilon + lse.mean() - math.log(N))


# E-step.
weights, temperature_loss = weights_and_temperature_loss(x["q"], EPS, dual(x["log_temperature"]))
(grad_log_temperature,) = torch.autograd.grad(temperature_loss.sum(), x["log_temperature"])

# Action penalisation (MO-MPO).
a = x["actions"].detach()
cost = -torch.linalg.norm(a - a.clamp(-1.0, 1.0), dim=-1)
penalty_weights, penalty_loss = weights_and_temperature_loss(
    cost, EPS_PENALTY, dual(x["log_penalty_temperature"]))
(grad_log_penalty_temperature,) = torch.autograd.grad(
    penalty_loss.sum(), x["log_penalty_temperature"])
combined = weights + penalty_weights

# Decoupled M-step.
mu, sd = x["online_mean"], x["online_std"]
mu_old, sd_old = x["target_mean"].detach(), x["target_std"].detach()
alpha_mean, alpha_std = dual(x["log_alpha_mean"]), dual(x["log_alpha_std"])


def cross_entropy(mean, std):
    log_prob = Normal(mean[:, None, :], std[:, None, :]).log_prob(a).sum(-1)  # [B, N]
    return -(log_prob * combined).sum(1).mean()


ce = cross_entropy(mu, sd_old) + cross_entropy(mu_old, sd)
old = Normal(mu_old, sd_old)
kl_mean = kl_divergence(old, Normal(mu, sd_old)).mean(0)  # [D]
kl_std = kl_divergence(old, Normal(mu_old, sd)).mean(0)
kl_penalty = (alpha_mean.detach() * kl_mean).sum() + (alpha_std.detach() * kl_std).sum()
alpha_loss = (alpha_mean * (EPS_MEAN - kl_mean.detach())).sum() + (
    alpha_std * (EPS_STD - kl_std.detach())).sum()
m_loss = ce + kl_penalty + alpha_loss
grads = torch.autograd.grad(
    m_loss, [x["online_mean"], x["online_std"], x["log_alpha_mean"], x["log_alpha_std"]])

out = dict(inputs)
out.update({
    "weights": weights,
    "temperature_loss": temperature_loss.reshape(1),
    "grad_log_temperature": grad_log_temperature,
    "penalty_cost": cost,
    "penalty_weights": penalty_weights,
    "penalty_temperature_loss": penalty_loss.reshape(1),
    "grad_log_penalty_temperature": grad_log_penalty_temperature,
    "cross_entropy": ce.reshape(1),
    "kl_mean": kl_mean,
    "kl_std": kl_std,
    "kl_penalty": kl_penalty.reshape(1),
    "alpha_loss": alpha_loss.reshape(1),
    "m_loss": m_loss.reshape(1),
    "grad_online_mean": grads[0],
    "grad_online_std": grads[1],
    "grad_log_alpha_mean": grads[2],
    "grad_log_alpha_std": grads[3],
})
save("mpo", out)
for k in ["weights", "penalty_weights", "temperature_loss", "m_loss", "kl_mean", "kl_std",
          "grad_online_mean", "grad_log_alpha_std"]:
    print(k, out[k].detach().numpy().round(6).tolist())
