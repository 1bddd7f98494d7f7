"""Benchmark of the monolithic reference solver on one case of the seed 001 study.

The case is the one the study's ``run_case`` builds for 5 layers at 90 km/h (same
vehicle, track parameters, layout, time step, Hertz contact, no irregularity), so the
printed peaks can be checked against ``peaks.csv`` of a study run.

    python benchmarks/bench_monolithic.py [--layers 5] [--speed 90] [--profile-top 10]

Three runs of the same case:

1. timed (nothing else attached): set-up time (assembly, factorisation, static state),
   stepping wall time, time per step, real-time factor (simulated s per wall s);
2. under ``tracemalloc``: peak of the Python/numpy heap (allocations are slower here);
3. under ``cProfile``: the top functions by own time (the profiler adds overhead).

The peak RSS (VmHWM, :func:`master.output.results.peak_rss_mib`) is that of the whole process.  Nothing
is asserted about time; the figures depend on the machine and its BLAS threads.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import os
import platform
import pstats
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # run from a checkout

import numpy as np  # noqa: E402
import scipy  # noqa: E402

from master.output.results import peak_rss_mib as max_rss_mib  # noqa: E402
from master.studies.layer_study import StudySettings, build_case  # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--speed", type=float, default=90.0, help="train speed [km/h]")
    parser.add_argument("--profile-top", type=int, default=10)
    args = parser.parse_args(argv)
    settings = StudySettings()

    print(f"monolithic solver benchmark: seed 001 study case, {args.layers} layers, "
          f"{args.speed:g} km/h")
    print(f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} CPUs, {platform.machine()}")

    # 1. timed run ---------------------------------------------------------------------
    t0 = time.perf_counter()
    solver, layout = build_case(args.layers, args.speed, settings)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = solver.run(layout.end_time)
    wall = time.perf_counter() - t0
    steps = result.metadata["steps"]
    simulated = steps * solver.time_step
    window = (layout.passage_start, layout.passage_end)
    integ = solver.integrator
    factor = (f"banded Cholesky, semi-bandwidth {integ.banded.bandwidth}, kernel {'C' if integ.kernel else 'numpy'}"
              if integ.banded is not None else 'SuperLU')
    rss_after_timed = max_rss_mib()

    print()
    print(f"DOFs                      {solver.size} (train {solver.train.size}, "
          f"track {solver.track.size})")
    print(f"track length              {solver.track.length:.1f} m, "
          f"{solver.track.support_count} supports, {solver.track.element_count} rail elements")
    print(f"time step                 {solver.time_step:g} s")
    print(f"steps                     {steps}")
    print(f"simulated time            {simulated:.4f} s")
    print(f"set-up (assembly, factor, static state) {setup:.3f} s   ({factor})")
    print(f"wall time (stepping)      {wall:.3f} s")
    print(f"time per step             {1e6 * wall / steps:.1f} us")
    print(f"real-time factor          {simulated / wall:.4f} simulated s per wall s "
          f"({wall / simulated:.2f} wall s per simulated s)")
    print(f"inverse-column solves     {solver.cache.solves} "
          f"(cache capacity {solver.cache.capacity} columns of {solver.cache.size})")
    print(f"max RSS after timed run   {rss_after_timed:.1f} MiB")
    print(f"check: peak support force {result.peak('support_force_foundation', window):.1f} N, "
          f"peak rail displacement {result.peak('rail_displacement', window):.6e} m "
          f"(passage window {window[0]:.3f}-{window[1]:.3f} s)")

    # 2. memory --------------------------------------------------------------------------
    del solver, result
    tracemalloc.start()
    solver, layout = build_case(args.layers, args.speed, settings)
    solver.run(layout.end_time)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    slab = solver.cache.columns.nbytes
    print()
    print(f"tracemalloc peak          {peak / 2**20:.1f} MiB (at end {current / 2**20:.1f} MiB; "
          f"of which inverse-column slab {slab / 2**20:.1f} MiB allocated)")
    print(f"max RSS (process)         {max_rss_mib():.1f} MiB")

    # 3. profile -------------------------------------------------------------------------
    del solver
    solver, layout = build_case(args.layers, args.speed, settings)
    profiler = cProfile.Profile()
    profiler.enable()
    solver.run(layout.end_time)
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.sort_stats("tottime").print_stats(args.profile_top)
    print()
    print(f"cProfile, stepping only, top {args.profile_top} by tottime "
          f"(total {stats.total_tt:.2f} s with profiler overhead):")
    lines = text.getvalue().splitlines()
    start = next((i for i, line in enumerate(lines) if line.lstrip().startswith("ncalls")), 0)
    print("\n".join(line for line in lines[start:] if line.strip()))


if __name__ == "__main__":
    main()
