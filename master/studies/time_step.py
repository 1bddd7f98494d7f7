"""Time-step convergence of the 3-D car on the 3-D tracks: the same case of
:mod:`master.studies.track3d` (one car at the given speed over the German low spectra)
run with halved time steps, and each result's difference from the finest run.

Newmark's average acceleration rule is second order: halving Δt should divide the
difference by about four once Δt resolves the response.  The wheel–rail force holds
the highest frequencies (the wheelset on the rail's contact stiffness, the P2 resonance
near 60–100 Hz on slab track, and the rail on its pads up to about 1 kHz), so its
unfiltered peak converges last; the indices (filtered, or over 2 m windows) first.

Run: ``python -m master.studies.time_step --track slab3d --time-steps 1e-3 5e-4 2.5e-4 1.25e-4``
(writes ``time_step.json`` and ``time_step.md``; docs/line3d_study.md quotes a run).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from master.studies.track3d import REPORTED, TRACKS, run_case

QUANTITIES = REPORTED + ("peak_wheel_load_kN", "min_wheel_load_kN", "peak_rail_acceleration",
                         "peak_support_acceleration")


def convergence(rows: list[dict]) -> list[dict]:
    """Each row's relative difference from the last (finest) row, per quantity."""
    finest = rows[-1]
    out = []
    for r in rows:
        diff = {}
        for q in QUANTITIES:
            if q in r and q in finest and finest[q]:
                diff[q] = (r[q] - finest[q]) / abs(finest[q])
        out.append({"time_step": r["time_step"], "difference": diff})
    return out


def markdown(rows: list[dict], differences: list[dict]) -> str:
    head = "| Δt [s] | steps | RTF | " + " | ".join(QUANTITIES) + " |"
    lines = [head, "|" + "---|" * (3 + len(QUANTITIES))]
    for r in rows:
        lines.append(f"| {r['time_step']:g} | {r['steps']} | {r['real_time_factor']:.3f} | "
                     + " | ".join(f"{r[q]:.4g}" if q in r else "–" for q in QUANTITIES) + " |")
    lines += ["", "Relative difference from the finest Δt:", "", head.replace("| steps | RTF ", ""),
              "|" + "---|" * (1 + len(QUANTITIES))]
    for d in differences:
        lines.append(f"| {d['time_step']:g} | " + " | ".join(
            f"{100 * d['difference'][q]:+.2f} %" if q in d["difference"] else "–" for q in QUANTITIES) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--track", choices=TRACKS, default="slab3d")
    parser.add_argument("--speed", type=float, default=300.0, help="[km/h]")
    parser.add_argument("--time-steps", type=float, nargs="+", default=[1e-3, 5e-4, 2.5e-4, 1.25e-4])
    parser.add_argument("--output", type=Path, default=Path("results/time_step"))
    args = parser.parse_args(argv)
    steps = sorted(args.time_steps, reverse=True)
    rows = []
    for dt in steps:
        row = run_case(args.track, args.speed, args.output / f"dt{dt:g}", dt)
        row["time_step"] = dt
        rows.append(row)
        print(json.dumps(row), flush=True)
    differences = convergence(rows)
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "time_step.json").write_text(json.dumps({"rows": rows, "differences": differences},
                                                           indent=2))
    text = markdown(rows, differences)
    (args.output / "time_step.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
