#!/usr/bin/env python3
"""The ripple without the lug count: the ω tail of the ADP servo whose resistance network is the
wheel-angle Fourier basis (not told N) against the servo told the right N and the same-knowledge
baselines told N = 15, for plant lug counts N under the physical lug phase with the higher lug
harmonics on (`paper-servo-wheel-harmonics`). Prints the markdown table of docs/results.md's
hand-written section.

    python3 examples/ripple_without_lug_count.py --tdadp target/release/tdadp --seeds 5

The baselines `smith-pi-dob` and `lqi-dob` run with their stored tuned gains (the tunings of
`paper-servo`'s bench in docs/results/tunings: tuned at N = 15 on the paper phase) and the
servo's disturbance observer told N = 15; their gains are not tuned again per N (the designer
of every controller here was told the plant of the preset).
"""

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

PRESET = "paper-servo-wheel-harmonics"
ROOT = Path(__file__).resolve().parent.parent


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def baseline_controller(tuning):
    """The `[controller]` of a stored `-dob` tuning, as `tdadp compare` builds it."""
    family = tuning["family"]
    a, rho = tuning["a"], tuning["rho"]
    second = [rho[i] * a[i] for i in range(2)]
    observer = ", ".join(f"{k} = {toml_value(v)}" for k, v in family["observer"].items())
    d = family["input_delay_estimate"]
    if family["family"] == "smith-pi":
        body = f'kind = "smith-pi", kp = {toml_value(a)}, ki = {toml_value(second)}'
    else:
        # LQ weights from bandwidths: q = (ω / b)², r = 1, with b_i the norm of row i of the
        # nominal input gain M⁻¹B of the paper's table (shear radius r_s = 0.095 m, m = 26.4 kg,
        # d = 0.2 m, I = 1 kg m²), as `tdadp compare` computes it.
        r_s, m, d_half, inertia = 0.095, 26.4, 0.2, 1.0
        b = [math.sqrt(2) / (r_s * m), math.sqrt(2) * d_half / (r_s * inertia)]
        q_e = [(a[i] / b[i]) ** 2 for i in range(2)]
        q_s = [(second[i] / b[i]) ** 2 for i in range(2)]
        body = f'kind = "lqi", q_e = {toml_value(q_e)}, q_sigma = {toml_value(q_s)}, r = 1.0'
    return f"{{ {body}, input_delay_estimate = {d}, disturbance_observer = {{ {observer} }} }}"


def omega_tail(tdadp, lugs, seed, sets, out):
    cmd = [tdadp, "run", PRESET, "--out", str(out), "--force", "--seed", str(seed),
           "--set", f"plant.soil.lug_count={lugs}"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True)
    summary = json.loads((out / "summary.json").read_text())
    if summary["termination"]["status"] != "completed":
        sys.exit(f"{cmd}: {summary['termination']}")
    return {t["channel"]: t["tail"]["rms"] for t in summary["metrics"]["tracking"]}["omega"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tdadp", default=str(ROOT / "target/release/tdadp"))
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--lugs", default="12,13,14,15,16,17,18")
    p.add_argument("--tunings", default=str(ROOT / "docs/results/tunings"))
    args = p.parse_args()
    tunings = {}
    for f in sorted(Path(args.tunings).glob("*-dob-*.json")):
        t = json.loads(f.read_text())["tuning"]
        if t["scenario"] == "paper-servo":
            tunings[t["name"]] = t
    variants = {
        "fourier": ['controller.ripple_basis={ kind = "wheel-fourier" }'],
        "told N": None,  # filled per N
        "told 15": [],
    }
    for name in ("smith-pi-dob", "lqi-dob"):
        variants[name] = [f"controller={baseline_controller(tunings[name])}"]
    print("| plant N | servo, Fourier basis | servo told N | servo told 15 | smith-pi-dob (told 15)"
          " | lqi-dob (told 15) | Fourier / told N | Fourier / best baseline |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for lugs in [int(x) for x in args.lugs.split(",")]:
            mean = {}
            for name, sets in variants.items():
                if sets is None:
                    sets = [f"controller.lug_count={lugs}"]
                tails = [omega_tail(args.tdadp, lugs, s, sets, Path(tmp) / f"{name}-{s}")
                         for s in range(1, args.seeds + 1)]
                mean[name] = statistics.mean(tails)
            best = min(mean["smith-pi-dob"], mean["lqi-dob"])
            print(f"| {lugs} | {mean['fourier']:.2e} | {mean['told N']:.2e} | {mean['told 15']:.2e}"
                  f" | {mean['smith-pi-dob']:.2e} | {mean['lqi-dob']:.2e}"
                  f" | {mean['fourier'] / mean['told N']:.2f} | {mean['fourier'] / best:.2f} |",
                  flush=True)


if __name__ == "__main__":
    main()
