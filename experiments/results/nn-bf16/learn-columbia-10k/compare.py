# Mean loss terms of the four runs over three stretches of agent steps (docs/nn.md, "bf16 on AMX").
import json, os, statistics as st, sys
root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
runs = {d: [json.loads(l) for l in open(f'{root}/{d}/metrics.jsonl')] for d in ['f32-s0','bf16-s0','f32-s1','bf16-s1']}
keys = ['model', 'image', 'reward', 'div', 'value', 'actor']
def seg(M, k, a, b):
    v = [m['loss'][k] for m in M if a <= m['step'] < b and k in m['loss'] and m['loss'][k] == m['loss'][k]]
    return st.mean(v) if v else float('nan')
print(f"{'term':8} {'steps':>12} " + " ".join(f"{d:>9}" for d in runs))
for k in keys:
    for a, b in [(5000, 6500), (6500, 8000), (8000, 10001)]:
        print(f"{k:8} {a:>6}-{b:<6} " + " ".join(f"{seg(M,k,a,b):9.3f}" for M in runs.values()))
