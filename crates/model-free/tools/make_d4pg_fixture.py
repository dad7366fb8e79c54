"""The D4PG fixture: acme's categorical critic loss (`tf/losses/distributional.py`: `l2_project`,
`categorical`) and DPG loss (`tf/losses/dpg.py`, dq/da clipped by norm 1) in PyTorch for fixed
weights and one batch (obs dim 5, LayerNorm-MLPs with hidden [8, 8], batch 4, 11 atoms on
[-10, 10]), so that
crates/model-free/tests/d4pg_fixture.rs can compare ours.

Run from crates/model-free/tools: `/work/torchvenv/bin/python make_d4pg_fixture.py`. Writes
tests/fixtures/d4pg.safetensors. Everything is computed in float64 from float32 inputs.

Saved: the weights under our parameter names (`actor/in/weight`, `target/critic/norm/bias`,
`critic/out/1/weight`, ...), the
batch (`obs`, `actions`, `rewards`, `discounts`, `next_obs`); a stand-alone projection case
(`proj/probs`, `proj/rewards`, `proj/discounts` -> `proj/m`) whose shifted atoms leave the support
on both sides and include a terminal (discount 0); and for the batch `target_m` (the projected
target distribution), `critic_loss`, `policy_loss`, `dqda` (clipped), and the gradients
`grad/critic_loss/critic/in/weight`, `grad/policy_loss/actor/in/weight`.
"""
import math

import torch
import torch.nn.functional as F

from fixture_io import save

torch.manual_seed(1)
D, H, B, A, K = 5, 8, 4, 2, 11
VMIN, VMAX = -10.0, 10.0
f32 = lambda t: t.float().double()
SUPPORT = torch.linspace(VMIN, VMAX, K, dtype=torch.float64)


def l2_project(z_p, p, z_q):
    """acme's l2_project: the distribution p on atoms z_p [B, Kp] onto the support z_q [Kq]."""
    vmin, vmax = z_q[0], z_q[-1]
    d_pos = torch.cat([z_q, z_q[-1:]])[1:] - z_q
    d_neg = z_q - torch.cat([z_q[:1], z_q])[:-1]
    z_p = torch.clamp(z_p, vmin, vmax)[:, None, :]
    z_q = z_q[None, :, None]
    d_pos = torch.where(d_pos > 0, 1.0 / torch.where(d_pos > 0, d_pos, 1.0), 0.0)[None, :, None]
    d_neg = torch.where(d_neg > 0, 1.0 / torch.where(d_neg > 0, d_neg, 1.0), 0.0)[None, :, None]
    delta_qp = z_p - z_q
    d_sign = (delta_qp >= 0).double()
    delta_hat = d_sign * delta_qp * d_pos - (1 - d_sign) * delta_qp * d_neg
    return torch.sum(torch.clamp(1 - delta_hat, 0, 1) * p[:, None, :], 2)


def c51_project(rewards, discounts, p):
    """Bellemare et al.'s floor/ceil projection, an independent check of l2_project."""
    dz = (VMAX - VMIN) / (K - 1)
    m = torch.zeros_like(p)
    for b in range(p.shape[0]):
        for j in range(K):
            tz = min(max(float(rewards[b] + discounts[b] * SUPPORT[j]), VMIN), VMAX)
            pos = (tz - VMIN) / dz
            lo, hi = math.floor(pos), math.ceil(pos)
            if lo == hi:
                m[b, lo] += p[b, j]
            else:
                m[b, lo] += p[b, j] * (hi - pos)
                m[b, hi] += p[b, j] * (pos - lo)
    return m


def linear(n_in, n_out):
    lin = torch.nn.Linear(n_in, n_out)
    return lin.weight.detach().double(), lin.bias.detach().double()


W = {}
for prefix in ("", "target/"):
    for name, n_in, n_out in (("actor", D, A), ("critic", D + A, K)):
        n = prefix + name
        W[f"{n}/in/weight"], W[f"{n}/in/bias"] = linear(n_in, H)
        # LayerNorm scale and shift away from 1 and 0, so that the test sees them used.
        W[f"{n}/norm/weight"] = f32(1 + 0.1 * torch.randn(H))
        W[f"{n}/norm/bias"] = f32(0.1 * torch.randn(H))
        W[f"{n}/out/0/weight"], W[f"{n}/out/0/bias"] = linear(H, H)
        W[f"{n}/out/1/weight"], W[f"{n}/out/1/bias"] = linear(H, n_out)
# A sharper online critic, so that some rows of dq/da exceed norm 1 and are clipped.
W["critic/out/1/weight"] = f32(W["critic/out/1/weight"] * 4)
for v in W.values():
    v.requires_grad_(True)


def mlp(name, x):
    """acme's LayerNormMLP (Linear, LayerNorm, tanh, ELU layers) and an output layer."""
    h = F.linear(x, W[f"{name}/in/weight"], W[f"{name}/in/bias"])
    h = torch.tanh(F.layer_norm(h, (H,), W[f"{name}/norm/weight"], W[f"{name}/norm/bias"], eps=1e-5))
    h = F.elu(F.linear(h, W[f"{name}/out/0/weight"], W[f"{name}/out/0/bias"]))
    return F.linear(h, W[f"{name}/out/1/weight"], W[f"{name}/out/1/bias"])


def policy(prefix, o):
    return torch.tanh(mlp(prefix + "actor", o))


def critic(prefix, o, a):
    return mlp(prefix + "critic", torch.cat([o, a], 1))


# A stand-alone projection: above vmax, below vmin, a terminal, and an ordinary n-step shift.
proj_probs = f32(torch.softmax(torch.randn(B, K), 1))
proj_rewards = f32(torch.tensor([1.3, 50.0, -50.0, 0.7]))
proj_discounts = f32(torch.tensor([0.99 ** 5, 0.95, 1.0, 0.0]))
proj_m = l2_project(proj_rewards[:, None] + proj_discounts[:, None] * SUPPORT[None, :], proj_probs, SUPPORT)
assert torch.allclose(proj_m, c51_project(proj_rewards, proj_discounts, proj_probs), atol=1e-12)
assert torch.allclose(proj_m.sum(1), torch.ones(B, dtype=torch.float64))

obs = f32(torch.randn(B, D))
actions = f32(torch.rand(B, A) * 2 - 1)
rewards = f32(torch.tensor([3.0, -1.0, 9.5, 0.2]))
# n-step bootstrap γ^5, a crash (0), a time limit after two rewards (γ²), γ^5.
discounts = f32(torch.tensor([0.99 ** 5, 0.0, 0.99 ** 2, 0.99 ** 5]))
next_obs = f32(torch.randn(B, D))

# Critic (acme `categorical`): the target critic at (o_t, π_target(o_t)), projected.
with torch.no_grad():
    p_t = torch.softmax(critic("target/", next_obs, policy("target/", next_obs)), 1)
    target_m = l2_project(rewards[:, None] + discounts[:, None] * SUPPORT[None, :], p_t, SUPPORT)
logits = critic("", obs, actions)
critic_loss = -(target_m * torch.log_softmax(logits, 1)).sum(1).mean()
(g_critic,) = torch.autograd.grad(critic_loss, [W["critic/in/weight"]])

# Actor (acme `dpg` at o_t): dq/da of the critic's mean, clipped by norm 1 per row.
a_t = policy("", next_obs)
q_t = (torch.softmax(critic("", next_obs, a_t), 1) * SUPPORT).sum(1)
(dqda,) = torch.autograd.grad(q_t.sum(), [a_t], retain_graph=True)
dqda = dqda / torch.clamp(dqda.norm(dim=1, keepdim=True), min=1.0)
target_a = (a_t + dqda).detach()
policy_loss = (0.5 * ((target_a - a_t) ** 2).sum(1)).mean()
(g_actor,) = torch.autograd.grad(policy_loss, [W["actor/in/weight"]])

out = {k: v.detach() for k, v in W.items()}
out.update({
    "obs": obs, "actions": actions, "rewards": rewards, "discounts": discounts, "next_obs": next_obs,
    "proj/probs": proj_probs, "proj/rewards": proj_rewards, "proj/discounts": proj_discounts,
    "proj/m": proj_m, "target_m": target_m, "critic_loss": critic_loss.detach().view(1),
    "policy_loss": policy_loss.detach().view(1), "dqda": dqda,
    "grad/critic_loss/critic/in/weight": g_critic, "grad/policy_loss/actor/in/weight": g_actor,
})
save("d4pg", out)
print({"critic_loss": critic_loss.item(), "policy_loss": policy_loss.item(), "dqda_norms": dqda.norm(dim=1).tolist()})
