"""The Python package's speed targets, measured side by side in one run (not a test):

1. the vector env at N = 1024 with random actions: aggregate env steps/s, against
   gymnasium.vector.SyncVectorEnv of the single env (target ≥ 1 M/s and ≥ 50×);
2. the single env's step() overhead over the Rust step (target ≤ 2 µs): the step through
   Python against the library's own step, measured by `cargo run --release -p tdadp --example
   env_step` (a number printed below when the binary is given with --rust-step-ns);
3. tdadp.run("paper") against the same run through the Rust library (target within 10 %).

    python examples/python/benchmark.py [--rust-bin target/release/examples/env_step]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time

import gymnasium as gym
import numpy as np

import tdadp
from tdadp.envs import WMREnv, WMRVectorEnv


def best(f, repeat=3):
    return min(f() for _ in range(repeat))


def vector_rate(n=1024, steps=200):
    vec = WMRVectorEnv(num_envs=n, scenario="paper")
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-10, 10, size=(steps, n, 2))

    def once():
        t = time.perf_counter()
        for k in range(steps):
            vec.step(actions[k])
        return time.perf_counter() - t

    return n * steps / best(once)


def sync_rate(n=1024, steps=5, bare=False):
    if bare:
        vec = gym.vector.SyncVectorEnv([lambda: WMREnv("paper") for _ in range(n)])
    else:
        # As a user gets it: gym.make's wrappers around each env.
        vec = gym.make_vec("tdadp/WMR-v0", num_envs=n, vectorization_mode="sync", scenario="paper")
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-10, 10, size=(steps, n, 2))

    def once():
        t = time.perf_counter()
        for k in range(steps):
            vec.step(actions[k])
        return time.perf_counter() - t

    return n * steps / best(once)


def single_step_ns(steps=20000):
    env = WMREnv("paper")
    a = np.array([1.0, -1.0])

    def once():
        env.reset(seed=0)
        t = time.perf_counter()
        for _ in range(steps - 1):
            env.step(a)
        return (time.perf_counter() - t) / (steps - 1)

    return best(once) * 1e9


def python_run_s():
    def once():
        t = time.perf_counter()
        tdadp.run("paper", record=True)
        return time.perf_counter() - t

    # Best of 9, as the Rust side: a 60 ms run on a shared VM varies by ±30 % between tries.
    return best(once, repeat=9)


def rust(bin_path):
    """(Rust env step ns, Rust run s) from the example binary."""
    out = subprocess.run([bin_path], capture_output=True, text=True, check=True).stdout
    values = dict(line.split("=", 1) for line in out.split() if "=" in line)
    return float(values["env_step_ns"]), float(values["run_paper_s"])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--rust-bin", default="target/release/examples/env_step")
    p.add_argument("--n", type=int, default=1024)
    args = p.parse_args()
    rows = []
    v = vector_rate(args.n)
    s = sync_rate(args.n)
    bare = sync_rate(args.n, bare=True)
    rows.append((f"vector env, N = {args.n}, random actions", f"{v / 1e6:.2f} M steps/s", "≥ 1 M/s"))
    rows.append((f"gym.make_vec(..., vectorization_mode='sync'), N = {args.n}", f"{s / 1e3:.1f} k steps/s", ""))
    rows.append(("vector / that SyncVectorEnv", f"{v / s:.0f}×", "≥ 50×"))
    rows.append((f"SyncVectorEnv of bare WMREnv (no gym.make wrappers)", f"{bare / 1e3:.1f} k steps/s", ""))
    rows.append(("vector / bare SyncVectorEnv", f"{v / bare:.0f}×", ""))
    py_step = single_step_ns()
    py_run = python_run_s()
    if os.path.exists(args.rust_bin):
        rust_step, rust_run = rust(args.rust_bin)
        rows.append(("single env step() from Python", f"{py_step:.0f} ns", ""))
        rows.append(("the same step in Rust (Env::step)", f"{rust_step:.0f} ns", ""))
        rows.append(("overhead of the Python step", f"{(py_step - rust_step) / 1e3:.2f} µs", "≤ 2 µs"))
        rows.append(('tdadp.run("paper")', f"{py_run:.3f} s", ""))
        rows.append(("experiment::run of paper in Rust", f"{rust_run:.3f} s", ""))
        rows.append(("Python / Rust", f"{100 * (py_run / rust_run - 1):+.1f} %", "within 10 %"))
    else:
        rows.append(("single env step() from Python", f"{py_step:.0f} ns", f"(no {args.rust_bin})"))
        rows.append(('tdadp.run("paper")', f"{py_run:.3f} s", ""))
    w = max(len(r[0]) for r in rows)
    print(f"| {'what'.ljust(w)} | measured | target |")
    print(f"|{'-' * (w + 2)}|---|---|")
    for r in rows:
        print(f"| {r[0].ljust(w)} | {r[1]} | {r[2]} |")


if __name__ == "__main__":
    main()
