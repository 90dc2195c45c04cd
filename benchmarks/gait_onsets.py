"""When each gait came in locomotion runs: the first call at which each kind of command's
training tracking error (``track/<kind>`` in metrics.jsonl) fell below a threshold, in env
steps and in seconds of the run (its calls' times summed, the compile included), and the
last call's errors.

    python benchmarks/gait_onsets.py RUN [RUN ...] [--threshold 0.3]

The errors count every step, pushes and command changes too, so a gait that tracks well
reads 0.1-0.2 here; 0.3 m/s (or rad/s) is about half of standing still's error.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from lovon_jax.envs.locomotion_config import TRACKED_COMMANDS


def read_calls(run: Path) -> list[dict]:
    path = run / "metrics.jsonl"
    if not path.is_file():
        raise SystemExit(f"{run}: no metrics.jsonl (is it a locomotion run directory?)")
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not rows or f"track/{TRACKED_COMMANDS[0]}" not in rows[-1]:
        raise SystemExit(f"{path}: no track/* metrics (runs before 2026-12-23 session 25 lack them)")
    return rows


def onsets(rows: list[dict], threshold: float) -> dict[str, tuple[int, float] | None]:
    """kind -> (env steps, seconds) of the first call under ``threshold``, or None."""
    found: dict[str, tuple[int, float] | None] = dict.fromkeys(TRACKED_COMMANDS)
    seconds = 0.0
    for row in rows:
        seconds += row["time_s"]
        for kind in TRACKED_COMMANDS:
            error = row.get(f"track/{kind}", math.nan)
            if found[kind] is None and error < threshold:
                found[kind] = (row["step"], seconds)
    return found


def table(runs: list[Path], threshold: float) -> str:
    head = "| run | " + " | ".join(f"{k}: onset / last" for k in TRACKED_COMMANDS) + " |"
    lines = [head, "| --- |" + " --- |" * len(TRACKED_COMMANDS)]
    for run in runs:
        rows = read_calls(run)
        cells = []
        for kind, onset in onsets(rows, threshold).items():
            last = rows[-1].get(f"track/{kind}", math.nan)
            when = "never" if onset is None else f"{onset[0] / 1e6:.0f}M steps, {onset[1]:.0f} s"
            cells.append(f"{when} / {last:.3f}")
        lines.append(f"| {run} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--threshold", type=float, default=0.3)
    args = parser.parse_args()
    rows = table(args.runs, args.threshold)
    print(f"first call under {args.threshold} (m/s; rad/s for turns on the spot) / last call's error")
    print(rows)


if __name__ == "__main__":
    main()
