"""Writes tests/fixtures/behavior.json: DreamerV1's λ-return, discount weights and actor-loss
value, and the actor head's mean/std transform, computed with numpy from random inputs.

    python3 crates/dreamer-agent/tools/make_fixtures.py
"""
import json
import pathlib

import numpy as np

rng = np.random.default_rng(7)
H, N, LAM = 6, 3, 0.95
reward = rng.normal(0.0, 1.0, (H, N))
discount = rng.uniform(0.8, 1.0, (H, N))
value = rng.normal(0.0, 2.0, (H, N))

# danijar/dreamer tools.lambda_return on reward[:-1], value[:-1], pcont[:-1], bootstrap value[-1].
r, v, g = reward[:-1], value[:-1], discount[:-1]
next_values = np.concatenate([v[1:], value[-1:]], 0)
inputs = r + g * next_values * (1 - LAM)
returns = np.zeros_like(r)
last = value[-1]
for t in reversed(range(H - 1)):
    last = inputs[t] + g[t] * LAM * last
    returns[t] = last
weights = np.cumprod(np.concatenate([np.ones((1, N)), discount[:-2]], 0), 0)
actor_loss = -np.mean(weights * returns)

raw = rng.normal(0.0, 2.0, (N, 4))
scale, init_std, min_std = 5.0, 5.0, 1e-4
mean = scale * np.tanh(raw[:, :2] / scale)
softplus = lambda x: np.log1p(np.exp(x))
std = softplus(raw[:, 2:] + np.log(np.exp(init_std) - 1)) + min_std

out = {
    "H": H, "N": N, "lambda": LAM,
    "reward": reward.ravel().tolist(), "discount": discount.ravel().tolist(),
    "value": value.ravel().tolist(), "returns": returns.ravel().tolist(),
    "weights": weights.ravel().tolist(), "actor_loss": float(actor_loss),
    "actor_raw": raw.ravel().tolist(), "actor_mean": mean.ravel().tolist(),
    "actor_std": std.ravel().tolist(),
}
path = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "behavior.json"
path.write_text(json.dumps(out, indent=1) + "\n")
print("wrote", path)
