"""Shared pieces of the co-simulation tests: scenarios from dicts, in-process coupled
systems, and runs of a system beside the monolithic reference."""
from __future__ import annotations

import contextlib
import copy
import dataclasses

import numpy as np

from master.cosim.coupling import CoupledSystem
from master.run import in_process_participants
from master.scenario import models
from master.scenario.scenario import scenario_from_dict

TIGHT = dict(displacement_absolute=1e-15, displacement_relative=1e-11, force_absolute=1e-6,
             force_relative=1e-11)


def scenario(data: dict, **coupling):
    """A scenario from a dict (the TOML shape), with coupling settings overridden."""
    data = copy.deepcopy(data)
    data.setdefault("coupling", {}).update(coupling)
    return scenario_from_dict(data)


def in_process_system(s, expose_compliance: bool = True) -> CoupledSystem:
    participants = in_process_participants(s, expose_compliance)
    graph = models.graph(s, expose_compliance)
    system = CoupledSystem(graph, participants, s.coupling, s.time_step)
    system.initialize()
    return system


@contextlib.contextmanager
def fmu_system(s, folder):
    """The scenario's FMUs (built into ``folder``) coupled along its graph and initialised;
    the FMUs are closed when the block ends."""
    from master.run import fmu_participants
    participants = fmu_participants(s, folder)
    try:
        system = CoupledSystem(models.graph(s), participants, s.coupling, s.time_step)
        system.initialize()
        yield system
    finally:
        for p in participants.values():
            p.close()


def run_beside_monolithic(system: CoupledSystem, s, steps: int, channels: dict):
    """Step ``system`` and the monolithic solver of ``s`` together; ``channels``:
    name -> (participant, output, monolithic record key or 'contact').  Returns
    {name: (co-simulation array, monolithic array)} and the step reports."""
    mono = models.monolithic_solver(s)
    got = {name: ([], []) for name in channels}
    reports = []
    for _ in range(steps):
        mono.step()
        reports.append(system.step())
        row = mono.record()
        for name, (participant, output, key) in channels.items():
            co = system.participants[participant].get_outputs([output])[output]
            ref = mono.contact_forces.copy() if key == "contact" else np.atleast_1d(row[key])
            got[name][0].append(co)
            got[name][1].append(ref)
    return {name: (np.array(a), np.array(b)) for name, (a, b) in got.items()}, reports, mono


def step_beside_monolithic_3d(system: CoupledSystem, mono, steps: int, observed=None):
    """Initialize the 3-D monolithic solver ``mono`` and step it beside ``system``: the
    vehicle's contact forces of both, per step, and (``observed`` = (participant,
    output)) that output of the co-simulation per step."""
    mono.initialize()
    co, ref, seen = [], [], []
    for _ in range(steps):
        system.step()
        mono.step()
        co.append(system.participants["vehicle"].get_outputs(["contact_force"])["contact_force"])
        ref.append(mono.forces.copy())
        if observed is not None:
            who, output = observed
            seen.append(system.participants[who].get_outputs([output])[output])
    return np.array(co), np.array(ref), np.array(seen)


def relative_error(co: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(co - ref)) / np.max(np.abs(ref)))


def replace(s, **fields):
    return dataclasses.replace(s, **fields)
