"""Any linear substructure (bridge, tunnel; full FE or modal) as a partitioned subsystem.

Inputs at t_{n+1}: the track's lowest-layer displacement and velocity at the interface
points.  The substructure carries the interface spring–dashpots' own part K_SS (Eq. 8)
and computes the force on itself F_S = −K_ST·X_T − C_ST·Ẋ_T (Eq. 9); it outputs its
displacement and velocity at the interface points and that force per point.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .integrators import NewmarkBeta, StaticSolver
from .interface import TrackSubstructureInterface

if TYPE_CHECKING:
    from ..kinds import SubstructureModel


def interface_rows(model: SubstructureModel, positions, offsets=None, components=None):
    """The substructure's rows at interface channels (Eq. 8–9 in vector form): its
    displacement in direction ``components`` (1 lateral y, 2 vertical; default vertical) at
    route ``positions`` and lateral ``offsets`` from the track axis (default 0).  A model
    with ``lateral_interface = True`` takes ``interface_rows(positions, offsets,
    components)``; any other model's ``interface_rows(positions)`` is vertical on the
    track axis: it serves vertical channels and refuses the others."""
    positions = np.asarray(positions, dtype=float)
    m = positions.size
    offsets = np.zeros(m) if offsets is None else np.broadcast_to(np.asarray(offsets, dtype=float), (m,))
    components = (np.full(m, 2) if components is None
                  else np.broadcast_to(np.asarray(components, dtype=int), (m,)))
    if not np.all(np.isin(components, (1, 2))):
        raise ValueError(f"interface components must be 1 (lateral) or 2 (vertical), got "
                         f"{sorted(set(components.tolist()))}")
    if getattr(model, "lateral_interface", False):
        return model.interface_rows(positions, offsets, components)
    if np.any(components != 2):
        raise ValueError(f"{type(model).__name__} has vertical interface rows only: couple the "
                         "track's vertical channels alone (track lateral_interface = false)")
    return model.interface_rows(positions)   # vertical: the offsets do not matter


def carried_mass_matrix(interface: TrackSubstructureInterface, mass, carried=None):
    """The substructure's mass with the track mass it carries at the interface channels
    (the layers a track section leaves out, TTB-2D's ballast on the deck): M + Wᵀ·diag(m)·W,
    the kinetic energy ½ m (w·Ẋ_S)² of a mass that moves with the substructure there."""
    if carried is None or not np.any(np.asarray(carried) > 0.0):
        return mass
    _, _, added = interface.coupling_matrices(np.broadcast_to(np.asarray(carried, dtype=float),
                                                              (interface.point_count,)))
    return mass + added


class SubstructureSubsystem:
    def __init__(self, model: SubstructureModel, interface_positions, interface_stiffness, interface_damping,
                 time_step: float, interface_offsets=None, interface_components=None,
                 interface_mass=None):
        self.model = model
        rows = interface_rows(model, interface_positions, interface_offsets, interface_components)
        m = rows.dofs.shape[0]
        # the track side is not assembled here: track_dofs are placeholders 0..m-1
        self.interface = TrackSubstructureInterface(np.arange(m), rows, interface_stiffness,
                                                    interface_damping, m, model.size)
        _, _, K_add = self.interface.stiffness_matrices()
        _, _, C_add = self.interface.damping_matrices()
        self.stiffness = model.stiffness + K_add
        self.damping = model.damping + C_add
        self.mass = carried_mass_matrix(self.interface, model.mass, interface_mass)
        self.integrator = NewmarkBeta(self.mass, self.damping, self.stiffness, time_step)
        self.track_displacement = np.zeros(m)
        self.track_velocity = np.zeros(m)
        self._static = StaticSolver()

    @property
    def time(self) -> float:
        return self.integrator.time

    def initialize(self, track_displacement) -> None:
        self.track_displacement = np.asarray(track_displacement, dtype=float).copy()
        force = self.interface.force_on_substructure(self.track_displacement, 0.0 * self.track_displacement)
        u = self._static.solve(self.stiffness, force)
        self.integrator.initialize(u, acceleration=np.zeros(self.model.size))

    def step(self, track_displacement, track_velocity) -> None:
        self.track_displacement = np.asarray(track_displacement, dtype=float).copy()
        self.track_velocity = np.asarray(track_velocity, dtype=float).copy()
        self.integrator.step(self.interface.force_on_substructure(self.track_displacement,
                                                                  self.track_velocity))

    def interface_displacements(self) -> np.ndarray:
        return self.interface.substructure_point_values(self.integrator.u)

    def interface_velocities(self) -> np.ndarray:
        return self.interface.substructure_point_values(self.integrator.v)

    def interface_forces(self, displacements=None, velocities=None) -> np.ndarray:
        """Force of each interface spring–dashpot on the substructure (downward); the
        interface displacements and velocities when already at hand."""
        return self.interface.spring_forces(
            self.track_displacement, self.track_velocity,
            self.interface_displacements() if displacements is None else displacements,
            self.interface_velocities() if velocities is None else velocities)

    def record(self) -> dict:
        return self.model.record(self.integrator.u, self.integrator.v, self.integrator.a)

    def snapshot(self):
        return (self.integrator.snapshot(), self.track_displacement.copy(), self.track_velocity.copy())

    def restore(self, snapshot) -> None:
        state, zt, vt = snapshot
        self.integrator.restore(state)
        self.track_displacement, self.track_velocity = zt.copy(), vt.copy()
