"""States per second from Python: the vectorised `Model.states` over NumPy arrays against a
Python loop over `Model.state`, for Savage (1982) and the stress-coefficient model (the Rust
criterion benchmark of the same evaluation is `cargo bench -p granflow-rheology --bench states`).

    python crates/granflow-py/bench/states.py        # prints one JSON line per model
"""

import json
import platform
import time

import numpy as np

import granflow


def best(f, repeats=5):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(7)
    for kind, preset, lo in (("savage1982", "table-6.1", 0.7), ("stress-coefficient", "table-6.3", 0.66)):
        m = granflow.Model(kind, preset)
        n_vec, n_loop = 200_000, 5_000
        e = rng.uniform(lo, 1.2, n_vec)
        gd = 10 ** rng.uniform(-1.6, 1.0, n_vec)
        t_vec = best(lambda: m.states(e, gd))
        valid = m.states(e[:n_loop], gd[:n_loop])["valid"]
        pairs = [(float(a), float(b)) for a, b, ok in zip(e[:n_loop], gd[:n_loop], valid) if ok]
        t_loop = best(lambda: [m.state(a, b) for a, b in pairs], repeats=3)
        print(json.dumps({
            "model": kind,
            "vectorised_states_per_s": n_vec / t_vec,
            "loop_states_per_s": len(pairs) / t_loop,
            "ratio": (n_vec / t_vec) / (len(pairs) / t_loop),
            "valid_share": float(valid.mean()),
            "machine": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "granflow": granflow.__version__,
        }))


if __name__ == "__main__":
    main()
