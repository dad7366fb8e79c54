"""PPO fixture for crates/model-free/tests/ppo_fixture.rs: CleanRL's loss
(ppo_continuous_action.py) on a fixed minibatch of a tiny actor-critic, its gradients, and GAE on
a fixed two-environment rollout with a crash.

Run from this folder: python3 make_ppo_fixture.py (needs torch)."""
import torch
import torch.nn as nn

from fixture_io import save

torch.manual_seed(0)
D, H, B = 5, 8, 6
CLIP, ENT, VF = 0.2, 0.01, 0.5

actor = nn.Sequential(nn.Linear(D, H), nn.Tanh(), nn.Linear(H, 2))
critic = nn.Sequential(nn.Linear(D, H), nn.Tanh(), nn.Linear(H, 1))
log_std = nn.Parameter(torch.tensor([-0.3, 0.2]))
params = {
    "actor/0/weight": actor[0].weight, "actor/0/bias": actor[0].bias,
    "actor/1/weight": actor[2].weight, "actor/1/bias": actor[2].bias,
    "critic/0/weight": critic[0].weight, "critic/0/bias": critic[0].bias,
    "critic/1/weight": critic[2].weight, "critic/1/bias": critic[2].bias,
    "actor_log_std": log_std,
}

obs = torch.randn(B, D)
actions = torch.randn(B, 2)
with torch.no_grad():
    dist0 = torch.distributions.Normal(actor(obs), log_std.exp())
    # Old log-probabilities and values off by enough that some ratios and values clip.
    old_logp = dist0.log_prob(actions).sum(1) + 0.4 * torch.randn(B)
    old_values = critic(obs).squeeze(1) + 0.5 * torch.randn(B)
adv = torch.randn(B)
returns = torch.randn(B)

mean = actor(obs)
dist = torch.distributions.Normal(mean, log_std.exp().expand_as(mean))
logp = dist.log_prob(actions).sum(1)
ratio = (logp - old_logp).exp()
a = (adv - adv.mean()) / (adv.std() + 1e-8)
pg_loss = torch.max(-a * ratio, -a * torch.clamp(ratio, 1 - CLIP, 1 + CLIP)).mean()
v = critic(obs).squeeze(1)
v_unclipped = (v - returns) ** 2
v_clipped = old_values + torch.clamp(v - old_values, -CLIP, CLIP)
v_loss = 0.5 * torch.max(v_unclipped, (v_clipped - returns) ** 2).mean()
entropy = dist.entropy().sum(1).mean()
loss = pg_loss - ENT * entropy + VF * v_loss
loss.backward()

# GAE on [T, n] = [4, 2]; environment 1 crashes after step 1 (done), values [T + 1, n].
T, N, GAMMA, LAM = 4, 2, 0.9, 0.8
rewards = torch.randn(T, N)
values = torch.randn(T + 1, N)
dones = torch.zeros(T, N)
dones[1, 1] = 1.0
advs = torch.zeros(T, N)
last = torch.zeros(N)
for t in reversed(range(T)):
    cont = 1.0 - dones[t]
    delta = rewards[t] + GAMMA * cont * values[t + 1] - values[t]
    last = delta + GAMMA * LAM * cont * last
    advs[t] = last

out = {k: p.detach() for k, p in params.items()}
out.update({"grad/" + k: p.grad for k, p in params.items()})
out.update({
    "obs": obs, "actions": actions, "old_logp": old_logp, "old_values": old_values,
    "adv": adv, "returns": returns, "loss": loss.detach().reshape(1),
    "policy_loss": pg_loss.detach().reshape(1), "value_loss": v_loss.detach().reshape(1),
    "entropy": entropy.detach().reshape(1),
    "gae_rewards": rewards, "gae_values": values, "gae_dones": dones,
    "gae_advantages": advs, "gae_returns": advs + values[:T],
})
save("ppo", out)
