"""Typed results and named arrays: a run's summary as a `tdadp.types.Summary`, a
comparison's rows as a NumPy structured array (docs/python.md, "Typed results and named
arrays"). Checked with `mypy --strict` as well as run.

    pip install ./crates/tdadp-py
    python examples/python/typed_results.py
"""

from typing import List, Optional

import numpy as np

import tdadp
from tdadp.types import RunRecord, Summary


def tail_errors(row: RunRecord) -> List[Optional[float]]:
    """The tail RMS per channel (None for a diverged run)."""
    return row["tail_rms"]


def main() -> None:
    r = tdadp.run("paper-pid", overrides={"steps": 2000})
    summary: Summary = r.summary
    if summary["termination"]["status"] == "completed":
        first = summary["metrics"]["tracking"][0]
        print("channel", first["channel"], "whole-run RMS", first["whole"]["rms"])
    print("tail RMS per channel:", tail_errors(r.metrics))

    c = tdadp.compare(
        "paper-pid", seeds=2, variants=["feedforward-only", "pid"], corners=False, progress=False
    )
    rows = c.to_numpy()
    print("fields:", rows.dtype.names)
    for name in c.variants:
        mine = rows[rows["variant"] == name]
        print(f"{name}: mean tail RMS of v over {len(mine)} seeds = {np.mean(mine['tail_rms_v']):.3e}")


if __name__ == "__main__":
    main()
