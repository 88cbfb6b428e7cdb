"""scipy NdBSpline doing the same work as examples/eval_throughput.rs: point + unit
normal of a clamped cubic on an n x n control grid at m scattered (u, v), single thread.
Prints one JSON line (best of 3)."""
import json, sys, time
import numpy as np
from scipy.interpolate import NdBSpline

n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
m = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000
i, j = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
z = np.sin(i * 0.05) * np.cos(j * 0.03) * 50.0 + 0.1 * i
ctrl = np.stack([i * 30.0, j * 30.0, z], -1)
k = np.r_[[0.0] * 3, np.linspace(0, 1, n - 2), [1.0] * 3]
S = NdBSpline((k, k), ctrl, 3)
rng = np.random.default_rng(42)
uv = rng.random((m, 2))
best = float("inf")
for _ in range(3):
    t = time.perf_counter()
    P = S(uv); Su = S(uv, nu=[1, 0]); Sv = S(uv, nu=[0, 1])
    N = np.cross(Su, Sv); N /= np.linalg.norm(N, axis=1)[:, None]
    best = min(best, time.perf_counter() - t)
print(json.dumps({"grid": n, "points": m, "s": best}))
