"""Cost of the 3-D system: the nonlinear 3-D vehicle (S1002/UIC60, SHE) on the 3-D
ballasted track and on the slab track, coupled by the vehicle-contact scheme, alone and
over a bridge or a tunnel (full and modal; track, substructure and vehicle iterated).
For each case: DOFs of vehicle, track and substructure, wall time per step split by
participant, coupling iterations per step, real-time factor and peak memory, each case
in its own process (its own peak RSS).  Prints figures, asserts nothing.

    python benchmarks/bench_track3d.py [--steps 300] [--warmup 0] [--backend in-process|fmu] [--case NAME]
                                       [--time-step 2e-4]

The real-time factor depends on Δt: 2e-4 s is this benchmark's historical setting, 5e-4 s
the step of the 3-D studies (converged for the indices: ``master.studies.time_step``).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from master.output.results import peak_rss_mib as max_rss_mib  # noqa: E402

RESULT = "RESULT "
IRREGULARITY = {"kind": "random", "spectrum": "german-low", "wavelength_min": 2.0,
                "wavelength_max": 50.0, "seed": 7, "taper_length": 5.0,
                "directions": ["vertical", "alignment", "cross_level"]}
CASES = {
    "ballasted3d-1car-window": {"track": {"model": "ballasted3d", "layer_count": 3,
                                          "window_margin": 10.0}, "count": 1},
    "slab3d-1car": {"track": {"model": "slab3d"}, "count": 1,
                    "scenario": {"margin": 3.0, "approach": 5.0, "departure": 0.0}},
    "slab3d-1car-window": {"track": {"model": "slab3d", "window_margin": 10.0}, "count": 1},
    "ballasted3d-8cars-window": {"track": {"model": "ballasted3d", "layer_count": 3,
                                           "window_margin": 10.0}, "count": 8},
    "slab3d-8cars-window": {"track": {"model": "slab3d", "window_margin": 10.0}, "count": 8},
    # over substructures (issue 15): the track, the substructure and the vehicle iterated
    "ballasted3d-1car-window-bridge": {
        "track": {"model": "ballasted3d", "layer_count": 3, "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0},
        "bridge": {"model": "full", "parameters": {"spans": [
            {"length": 32.0, "bending_stiffness": 1.5e11, "mass_per_length": 30000.0}]}}},
    "ballasted3d-1car-window-tunnel-full": {
        "track": {"model": "ballasted3d", "layer_count": 3, "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0}, "tunnel": {"model": "full", "parameters": {"ring_count": 30}}},
    "ballasted3d-1car-window-tunnel-modal": {
        "track": {"model": "ballasted3d", "layer_count": 3, "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0}, "tunnel": {"model": "modal", "parameters": {"ring_count": 30}}},
    "ballasted3d-1car-window-bridge3d-full": {
        "track": {"model": "ballasted3d", "layer_count": 3, "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0}, "bridge3d": {"model": "full"}},
    "ballasted3d-1car-window-bridge3d-modal": {
        "track": {"model": "ballasted3d", "layer_count": 3, "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0}, "bridge3d": {"model": "modal"}},
    "slab3d-1car-window-bridge3d-modal": {
        "track": {"model": "slab3d", "window_margin": 10.0}, "count": 1,
        "scenario": {"approach": 3.0}, "bridge3d": {"model": "modal"}},
}
SUBSTRUCTURES = ("bridge", "bridge3d", "tunnel")




def scenario_data(name: str, time_step: float = 2e-4) -> dict:
    case = CASES[name]
    data = {"scenario": {"name": name, "speed_kmh": 300.0, "time_step": time_step,
                         "backend": "in-process", **case.get("scenario", {})},
            "vehicle": {"count": case["count"], "model": "3d"},
            "track": case["track"], "irregularity": IRREGULARITY}
    data.update({kind: case[kind] for kind in SUBSTRUCTURES if kind in case})
    return data


def worker(name: str, steps: int, backend: str, warmup: int = 0, time_step: float = 2e-4) -> dict:
    from master.cosim.coupling import CoupledSystem
    from master.run import fmu_participants, in_process_participants
    from master.scenario import models
    from master.scenario.scenario import scenario_from_dict
    s = scenario_from_dict(scenario_data(name, time_step))
    started = time.perf_counter()
    folder = tempfile.mkdtemp()
    participants = (fmu_participants(s, Path(folder)) if backend == "fmu"
                    else in_process_participants(s))
    spent = {n: 0.0 for n in participants}
    for n, p in participants.items():
        original = p.do_step

        def timed(time_, step, _original=original, _name=n):
            t0 = time.perf_counter()
            _original(time_, step)
            spent[_name] += time.perf_counter() - t0
        p.do_step = timed
    system = CoupledSystem(models.graph(s), participants, s.coupling, s.time_step)
    system.initialize()
    for _ in range(warmup):             # untimed: e.g. the first window period's columns
        system.step()
    for name in spent:
        spent[name] = 0.0
    setup = time.perf_counter() - started
    started = time.perf_counter()
    iterations = [system.step().iterations for _ in range(steps)]
    wall = time.perf_counter() - started
    track = models.track_model(s)
    substructure = next((n for n in participants if n in SUBSTRUCTURES), None)
    sub_dofs = int(participants[substructure].component.model.size
                if substructure and backend == "in-process" else 0)
    for p in participants.values():
        p.close()
    return {"case": name, "backend": backend, "steps": steps, "setup_s": setup,
            "us_per_step": 1e6 * wall / steps,
            "vehicle_us": 1e6 * spent["vehicle"] / steps, "track_us": 1e6 * spent["track"] / steps,
            "real_time_factor": steps * s.time_step / wall, "track_dofs": track.size,
            "vehicle_dofs": 38 * s.vehicle_count, "rss_mib": max_rss_mib(),
            "iterations": sum(iterations) / steps, "substructure_dofs": sub_dofs,
            "substructure_us": 1e6 * spent[substructure] / steps if substructure else 0.0}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=0,
                        help="untimed steps first (steady state after the column fill)")
    parser.add_argument("--backend", choices=("in-process", "fmu"), default="in-process")
    parser.add_argument("--case", choices=tuple(CASES))
    parser.add_argument("--time-step", type=float, default=2e-4, help="Δt [s]")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(RESULT + json.dumps(worker(args.case, args.steps, args.backend, args.warmup,
                                         args.time_step)))
        return
    names = [args.case] if args.case else list(CASES)
    print(f"{'case':38s} {'backend':10s} {'track DOFs':>10s} {'veh DOFs':>8s} {'sub DOFs':>8s} "
          f"{'us/step':>9s} {'vehicle':>8s} {'track':>8s} {'sub':>8s} {'iter':>5s} {'RTF':>6s} "
          f"{'RSS MiB':>8s}")
    for name in names:
        done = subprocess.run([sys.executable, __file__, "--worker", "--case", name, "--steps",
                               str(args.steps), "--backend", args.backend, "--warmup",
                               str(args.warmup), "--time-step", str(args.time_step)],
                              capture_output=True, text=True, cwd=ROOT)
        line = [x for x in done.stdout.splitlines() if x.startswith(RESULT)]
        if not line:
            print(f"{name}: failed\n{done.stderr[-2000:]}")
            continue
        r = json.loads(line[-1][len(RESULT):])
        print(f"{name:38s} {r['backend']:10s} {r['track_dofs']:10d} {r['vehicle_dofs']:8d} "
              f"{r['substructure_dofs']:8d} {r['us_per_step']:9.0f} {r['vehicle_us']:8.0f} "
              f"{r['track_us']:8.0f} {r['substructure_us']:8.0f} {r['iterations']:5.2f} "
              f"{r['real_time_factor']:6.3f} {r['rss_mib']:8.0f}")


if __name__ == "__main__":
    main()
