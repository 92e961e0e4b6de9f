"""The paper from Python: run it and plot with matplotlib, evaluate a small hand-written policy
against the ADP tracker through `evaluate`, and a vectorized rollout.

    pip install ./crates/tdadp-py matplotlib
    python examples/python/quickstart.py
"""

import numpy as np

import tdadp
from tdadp.envs import WMRVectorEnv

# 1. The paper's experiment (20 s at 1 kHz), as `tdadp run`.
result = tdadp.run("paper")
print(result, "tail RMS per channel:", result.metrics["tail_rms"])
t, v, v_d = result.column("t_s"), result.column("v"), result.column("v_d")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(t, v, label="v")
    ax.plot(t, v_d, "--", label="v_d")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m/s")
    ax.legend()
    fig.savefig("paper_v.png")
    print("wrote paper_v.png")
except ImportError:
    print("matplotlib not installed: the library's own figures instead")
print("figures:", result.plot("runs/python-paper"))

# 2. A hand-written policy against the ADP tracker, in the table of `compare`.
scenario = tdadp.Scenario("paper", overrides={"steps": 5000})


def proportional(obs):
    """τ = K (ξ_d(k + T̂2) − ξ(k)): the previewed reference (observation blocks in docs/python.md)."""
    y = obs[1:3]
    preview = obs[9:11]
    return np.clip(40.0 * (preview - y), -10.0, 10.0)


table = tdadp.evaluate(proportional, scenario, seeds=2, name="proportional", against=["adp"])
print(table.markdown())

# 3. A vectorized rollout: 256 robots, soil and input delay drawn per robot.
vec = WMRVectorEnv(
    num_envs=256,
    scenario="paper",
    draws={"plant.soil.k_rc": (0.05, 0.2), "plant.delay.input_max": (12, 16)},
)
obs, info = vec.reset(seed=0)
total = np.zeros(256)
for k in range(2000):
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    total += reward
print("mean return over 2 s of random torques:", total.mean())
