"""Nonlinear 3-D vehicle dynamics: rigid bodies on wheelsets with profile contact and creep.

The equations of motion, in the vehicle frame that moves along the track at the speed
V(t) (``fmus.vehicle.rigid3d`` axes and DOFs):

    M q̈ + C q̇ + K q = G + F_frame(t) + Q(q, q̇, t)

with M, C, K the linear suspension matrices, G the weights, F_frame the inertial loads of
the moving frame (cant-deficient centripetal acceleration in a curve, −m·a_nc on every
lateral DOF; the deceleration V̇, −m·V̇ on the longitudinal DOFs and I_y·V̇/r on the spin),
and Q the wheel–rail forces of ``fmus.contact.wheelset_contact.WheelsetRailContact``
(nonlinear in the wheelset DOFs and rates).

Time integration: Newmark's average-acceleration rule (β = 1/4, γ = 1/2; unconditionally
stable, no numerical damping, the integrator of the rest of RailCoSim) with Newton's
method on the displacement at t_{n+1}; the Jacobian of Q is a forward difference per
wheelset (each wheelset's forces depend on its own 5 DOFs and rates only), all
perturbations evaluated in one vectorised call.

Curves (constant curvature κ > 0 to the right, cant angle θ): the wheelsets see the track
centre line at y_t = κx²/2 and its direction ψ_t = κx (x of the wheelset from its car
body centre), and the frame turns at V·κ (in the creepages); the bodies carry
−m·(V²κ − gθ) laterally.  Suspension geometry in the curve is the straight-track one
(small angles, the usual quasi-static assumption).

:class:`WheelsetSystem` is the mechanical description the integrator needs (built from a
``RigidBodyTrain`` or as free wheelsets for closed-form checks); :class:`RailMotion` gives
the rails' lateral and vertical positions and velocities at the wheels (rigid track with
irregularities).  A flexible track joins through :class:`TrackCompliance` (Xu 2022
Eq. 6–7 condensed onto the contact points: the track's force-free rail motion at t_{n+1}
and its compliance there); Newton then solves the vehicle and the contact forces on the
track together, so the coupling is exact in one pass (``_coupled_newmark``).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..contact.wheelset_contact import WheelsetContactResult, WheelsetRailContact
from .rigid3d import (
    DOFS_PER_WHEELSET,
    GRAVITY,
    RigidBodyTrain,
)

BACKTRACK_LIMIT = 1.0 / 64.0     # smallest fraction of a Newton step the line search tries
NEWMARK_BETA = 0.25
NEWMARK_GAMMA = 0.5

# forward-difference steps of the contact Jacobian: (y, z, roll, yaw, spin) [m, rad] and
# their rates [m/s, rad/s]
JACOBIAN_STEPS = np.array([1e-7, 1e-9, 1e-9, 1e-7, 1e-6, 1e-5, 1e-6, 1e-6, 1e-5, 1e-4])


@dataclass
class WheelsetSystem:
    """What the nonlinear integrator needs of a vehicle (dense, n DOFs):
    ``mass``, ``damping``, ``stiffness``, ``gravity`` (weights, z down), the wheelset
    DOFs (n_ws, 5) in (y, z, roll, yaw, spin) order, each wheelset's position along the
    track relative to the train's reference (``wheelset_offsets``, for irregularities)
    and relative to its own car body centre (``wheelset_local_offsets``, for curves),
    the spin inertias, the lateral and longitudinal DOFs (every y resp. x DOF, where the
    moving frame's inertial loads act), the static wheel loads (n_ws·2, left and right)
    and ``static_state_of``: the static displacement with the wheels held vertically at
    given displacements (None: the wheelsets' own z and roll only)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gravity: np.ndarray
    wheelset_dofs: np.ndarray
    wheelset_offsets: np.ndarray
    wheelset_local_offsets: np.ndarray
    spin_inertias: np.ndarray
    lateral_dofs: np.ndarray
    longitudinal_dofs: np.ndarray
    static_wheel_loads: np.ndarray
    static_state_of: Callable[[np.ndarray], np.ndarray] | None = None
    names: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return self.mass.shape[0]

    @property
    def wheelset_count(self) -> int:
        return self.wheelset_dofs.shape[0]

    @classmethod
    def from_train(cls, train: RigidBodyTrain) -> WheelsetSystem:
        """The 38·n DOF train of ``fmus.vehicle.rigid3d``."""
        n_v = train.vehicle_count
        centres = np.repeat(-train.spacing * np.arange(n_v), 4)
        lateral = np.concatenate([train.carbody_dofs[:, 1], train.bogie_dofs[:, :, 1].ravel(),
                                  train.wheelset_dofs[:, 0]])
        longitudinal = np.concatenate([train.carbody_dofs[:, 0], train.bogie_dofs[:, :, 0].ravel()])
        _, loads = train.static_state()
        return cls(train.mass.toarray(), train.damping.toarray(), train.stiffness.toarray(),
                   train.gravity_force.copy(), train.wheelset_dofs.copy(),
                   train.wheelset_offsets.copy(), train.wheelset_offsets - centres,
                   np.repeat([v.wheelset_spin_inertia for v in train.vehicles], 4),
                   np.sort(lateral), np.sort(longitudinal), loads,
                   static_state_of=lambda z: train.static_state(z)[0],
                   names={"carbody": train.carbody_dofs, "bogie": train.bogie_dofs})

    @classmethod
    def free_wheelsets(cls, count: int, mass: float, roll_inertia: float, yaw_inertia: float,
                       spin_inertia: float, axle_load: float, lateral_stiffness: float = 0.0,
                       yaw_stiffness: float = 0.0, lateral_damping: float = 0.0,
                       yaw_damping: float = 0.0, spacing: float = 10.0) -> WheelsetSystem:
        """``count`` independent wheelsets (5 DOFs each) under a vertical ``axle_load`` [N]
        (besides their weight), held to the moving frame by lateral and yaw springs and
        dampers (0: free) — Klingel's and Wickens' wheelset."""
        n = DOFS_PER_WHEELSET * count
        dofs = np.arange(n).reshape(count, DOFS_PER_WHEELSET)
        mass = np.diag(np.tile([mass, mass, roll_inertia, yaw_inertia, spin_inertia], count))
        stiffness = np.diag(np.tile([lateral_stiffness, 0.0, 0.0, yaw_stiffness, 0.0], count))
        damping = np.diag(np.tile([lateral_damping, 0.0, 0.0, yaw_damping, 0.0], count))
        gravity = np.zeros(n)
        gravity[dofs[:, 1]] = mass[dofs[:, 1], dofs[:, 1]] * GRAVITY + axle_load
        offsets = -spacing * np.arange(count, dtype=float)
        loads = np.repeat(0.5 * gravity[dofs[:, 1]], 2)
        return cls(mass, damping, stiffness, gravity, dofs, offsets, np.zeros(count),
                   np.full(count, float(spin_inertia)), dofs[:, 0].copy(), np.zeros(0, dtype=int),
                   loads)


@dataclass
class RailState:
    """Rail positions and velocities at the wheels, each (n_ws, 2) [left, right]."""

    lateral: np.ndarray
    vertical: np.ndarray
    lateral_velocity: np.ndarray
    vertical_velocity: np.ndarray


class RailMotion:
    """Rigid track: the rails at wheel positions x follow the irregularity.

    ``irregularity`` is a 3-D irregularity with ``rail_lateral(x)``, ``rail_vertical(x)``
    and their x-derivatives ``rail_lateral_slope(x)``, ``rail_vertical_slope(x)``
    (arrays (…, 2) [left, right]), e.g. ``fmus.track.irregularity3d``; None: smooth
    track.  The rail velocity at a wheel moving at V is V·d/dx."""

    def __init__(self, irregularity=None):
        self.irregularity = irregularity

    def __call__(self, positions, speed: float, time: float) -> RailState:
        positions = np.asarray(positions, dtype=float)
        if self.irregularity is None:
            zero = np.zeros(positions.shape + (2,))
            return RailState(zero, zero, zero, zero)
        irr = self.irregularity
        return RailState(np.asarray(irr.rail_lateral(positions), dtype=float),
                         np.asarray(irr.rail_vertical(positions), dtype=float),
                         speed * np.asarray(irr.rail_lateral_slope(positions), dtype=float),
                         speed * np.asarray(irr.rail_vertical_slope(positions), dtype=float))


@dataclass
class TrackCompliance:
    """A flexible track's side of one step, condensed onto its p contact points (the
    mirror of the vertical vehicle's wheel compliance, Xu 2022 Eq. 6–7): the rail
    displacement and velocity at the points at t_{n+1} are

        r = free_displacement + compliance·f,   ṙ = free_velocity + rate_compliance·f

    for the point forces f (N; on the rail, along the point's direction), exactly (the
    track is linear).  The maps (p × 2·n_ws, wheels in (wheelset, left/right) order) say
    what each point carries: f = P_z·Q + P_y·Y (Q the wheels' vertical forces on their
    rails, down +; Y the lateral ones, to the right +) and where each wheel's rail is,
    z_rail = P_zᵀ·r, y_rail = P_yᵀ·r.  :func:`combined_rail_map`: one combined vertical rail,
    a point per wheelset; :func:`two_rail_maps`: a lateral and a vertical point per wheel."""

    free_displacement: np.ndarray
    free_velocity: np.ndarray
    compliance: np.ndarray
    rate_compliance: np.ndarray
    vertical_map: np.ndarray
    lateral_map: np.ndarray | None = None

    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(P_y, P_z) as arrays (a missing lateral map is zero)."""
        P_z = np.asarray(self.vertical_map, dtype=float)
        P_y = np.zeros_like(P_z) if self.lateral_map is None else np.asarray(self.lateral_map, dtype=float)
        return P_y, P_z


def combined_rail_map(wheelset_count: int) -> np.ndarray:
    """P_z of a track with one combined rail (the vertical-plane track): one point per
    wheelset, carrying both its wheels' vertical forces; both wheels see its motion."""
    return np.kron(np.eye(wheelset_count), np.ones((1, 2)))


def two_rail_maps(wheelset_count: int) -> tuple[np.ndarray, np.ndarray]:
    """(P_y, P_z) of a track with two rails: point 2w is wheel w's lateral rail motion and
    force, point 2w + 1 its vertical (``fmus.track.model3d`` point layout)."""
    wheels = 2 * wheelset_count
    P_y = np.zeros((2 * wheels, wheels))
    P_z = np.zeros((2 * wheels, wheels))
    P_y[2 * np.arange(wheels), np.arange(wheels)] = 1.0
    P_z[2 * np.arange(wheels) + 1, np.arange(wheels)] = 1.0
    return P_y, P_z


# forward-difference steps of the rail's motion at the wheels: vertical displacement,
# vertical velocity, lateral displacement, lateral velocity [m, m/s]
RAIL_JACOBIAN_STEPS = np.array([1e-9, 1e-6, 1e-7, 1e-5])
RAIL_QUANTITIES = ("vertical", "vertical_velocity", "lateral", "lateral_velocity")


class NewtonFailure(RuntimeError):
    """Newton's method did not converge in a step (the message says where and how far)."""


class NonlinearVehicleSimulation:
    """Time integration of :class:`WheelsetSystem` with nonlinear wheel–rail contact.

    ``speed``: constant V [m/s] or a callable t → V; ``rails``: a :class:`RailMotion` (or
    any callable (positions, V, t) → :class:`RailState`); ``curvature`` κ [1/m] and
    ``cant`` θ [rad] (constant); ``start_position``: where the train's reference is at
    t = 0 [m].  ``tolerance``: Newton stops when the residual is below
    tolerance·(largest weight) [N], or when its update is below ``displacement_tolerance``
    [m, rad] (roundoff level: the residual can stall at a few mN)."""

    def __init__(self, system: WheelsetSystem, contact: WheelsetRailContact, time_step: float,
                 speed: float | Callable[[float], float], rails=None, curvature: float = 0.0,
                 cant: float = 0.0, start_position: float = 0.0, tolerance: float = 1e-8,
                 max_iterations: int = 60, displacement_tolerance: float = 1e-12):
        if not time_step > 0:
            raise ValueError(f"time_step = {time_step!r} must be > 0 s")
        self.system = system
        self.contact = contact
        self.h = float(time_step)
        self.speed_of = speed if callable(speed) else (lambda t, v=float(speed): v)
        if not self.speed_of(0.0) > 0:
            raise ValueError(f"speed = {self.speed_of(0.0)!r} must be > 0 m/s")
        self.rails = rails if rails is not None else RailMotion()
        self._rigid_rails_key: tuple | None = None
        self._rigid_rails: RailState | None = None
        self.curvature = float(curvature)
        self.cant = float(cant)
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.displacement_tolerance = float(displacement_tolerance)
        self.time = 0.0
        self.position = float(start_position)
        n = system.size
        self.u = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.force_scale = max(float(np.max(np.abs(system.gravity))), 1.0)
        self.iterations = 0
        self.last_contact: WheelsetContactResult | None = None
        x = system.wheelset_local_offsets
        self.track_lateral = 0.5 * self.curvature * x * x       # centre line in the frame
        self.track_yaw = self.curvature * x
        # a flexible track (None: rigid) and its deflection at the wheels (n_ws, 2)
        self.track: TrackCompliance | None = None
        self.elastic_rail = np.zeros((system.wheelset_count, 2))
        self.elastic_rail_velocity = np.zeros((system.wheelset_count, 2))
        self.elastic_rail_lateral = np.zeros((system.wheelset_count, 2))
        self.elastic_rail_lateral_velocity = np.zeros((system.wheelset_count, 2))
        self.track_forces = np.zeros(0)
        self._block_rows = system.wheelset_dofs[:, :, None] + 0 * system.wheelset_dofs[:, None, :]
        self._block_cols = system.wheelset_dofs[:, None, :] + 0 * system.wheelset_dofs[:, :, None]
        self.vehicle_blocks = uncoupled_blocks(system)
        self._perturbation_cache: dict[bool, _Perturbations] = {}
        self._rail_index_cache: _RailIndex | None = None

    # --- loads ----------------------------------------------------------------------

    def _speed_and_rate(self, t: float) -> tuple[float, float]:
        v = float(self.speed_of(t))
        dt = 1e-4
        rate = (float(self.speed_of(t + dt)) - float(self.speed_of(max(t - dt, 0.0)))) / (
            t + dt - max(t - dt, 0.0))
        return v, rate

    def frame_loads(self, t: float) -> np.ndarray:
        """Weights plus the moving frame's inertial loads at t."""
        s = self.system
        v, rate = self._speed_and_rate(t)
        f = s.gravity.copy()
        uncompensated = v * v * self.curvature - GRAVITY * self.cant
        if uncompensated:
            f[s.lateral_dofs] -= np.diag(s.mass)[s.lateral_dofs] * uncompensated
        if rate:
            f[s.longitudinal_dofs] -= np.diag(s.mass)[s.longitudinal_dofs] * rate
            f[s.wheelset_dofs[:, 4]] += s.spin_inertias * rate / self.contact.centred_rolling_radius
        return f

    def rail_state(self, t: float, position: float) -> RailState:
        """The rails at the wheels: the rigid rails of :attr:`rails` (evaluated once per
        (t, position): the Newton iterations of a step share them) plus the track's
        lateral offset and its elastic motion."""
        v = float(self.speed_of(t))
        key = (t, position, v, id(self.rails))
        if self._rigid_rails_key != key:
            self._rigid_rails = self.rails(position + self.system.wheelset_offsets, v, t)
            self._rigid_rails_key = key
        rigid = self._rigid_rails
        assert rigid is not None
        return RailState(rigid.lateral + self.track_lateral[:, None] + self.elastic_rail_lateral,
                         rigid.vertical + self.elastic_rail,
                         rigid.lateral_velocity + self.elastic_rail_lateral_velocity,
                         rigid.vertical_velocity + self.elastic_rail_velocity)

    def contact_forces(self, u, v, t, position, jacobian: bool = False, rail_jacobian: bool = False):
        """Generalised contact forces (n,) at (u, v, t); with ``jacobian`` also
        (∂Q/∂u, ∂Q/∂v) (n × n, block per wheelset) and the contact result; with
        ``rail_jacobian`` also :class:`_RailDerivatives` (the flexible-track coupling).
        The derivatives are forward differences of one batched contact evaluation: the
        state, then each wheelset DOF and rate (and each rail quantity) perturbed."""
        s = self.system
        speed = float(self.speed_of(t))
        rails = self.rail_state(t, position)
        q, qd = u[s.wheelset_dofs], v[s.wheelset_dofs]
        rail = [getattr(rails, name) for name in RAIL_QUANTITIES]
        if jacobian:
            steps = self._perturbations(rail_jacobian)
            q_b, qd_b = q[None] + steps.q, qd[None] + steps.q_dot
            if rail_jacobian:
                rail = [value[None] + step for value, step in zip(rail, steps.rail)]
        else:
            q_b, qd_b = q[None], qd[None]
        vertical, vertical_velocity, lateral, lateral_velocity = rail
        result = self.contact.evaluate(q_b, qd_b, speed, lateral, vertical, lateral_velocity,
                                       vertical_velocity, self.track_yaw, self.curvature)
        forces = result.generalised_force
        generalised = np.zeros(s.size)
        np.add.at(generalised, s.wheelset_dofs, forces[0])
        base = _first(result)
        if not jacobian:
            return generalised, base
        derivative = (forces[1:1 + 2 * DOFS_PER_WHEELSET] - forces[0][None]) \
            / JACOBIAN_STEPS[:, None, None]                                   # (10, n_ws, 5)
        k_q = np.zeros((s.size, s.size))
        c_q = np.zeros((s.size, s.size))
        rows, cols = self._block_rows, self._block_cols       # (n_ws, 5, 5): [w, j, i]
        k_q[rows, cols] = np.transpose(derivative[:DOFS_PER_WHEELSET], (1, 2, 0))
        c_q[rows, cols] = np.transpose(derivative[DOFS_PER_WHEELSET:], (1, 2, 0))
        if not rail_jacobian:
            return generalised, base, k_q, c_q
        return generalised, base, k_q, c_q, self._rail_derivatives(result, forces)

    def _perturbations(self, rail: bool) -> _Perturbations:
        """The batch's perturbations (built once per kind): entry 0 the state, then each
        wheelset DOF (JACOBIAN_STEPS[:5]) and rate ([5:]) of every wheelset at once, then
        (``rail``) each rail quantity of RAIL_QUANTITIES, left and right wheel."""
        cached = self._perturbation_cache.get(rail)
        if cached is not None:
            return cached
        n_ws, n_dof = self.system.wheelset_count, DOFS_PER_WHEELSET
        batch = 1 + 2 * n_dof + (2 * len(RAIL_QUANTITIES) if rail else 0)
        q, q_dot = np.zeros((batch, n_ws, n_dof)), np.zeros((batch, n_ws, n_dof))
        for i in range(n_dof):
            q[1 + i, :, i] = JACOBIAN_STEPS[i]
            q_dot[1 + n_dof + i, :, i] = JACOBIAN_STEPS[n_dof + i]
        quantities = []
        entry = 1 + 2 * n_dof
        for step in (RAIL_JACOBIAN_STEPS if rail else ()):
            offset = np.zeros((batch, n_ws, 2))
            for side in range(2):
                offset[entry, :, side] = step
                entry += 1
            quantities.append(offset)
        cached = _Perturbations(q, q_dot, quantities)
        self._perturbation_cache[rail] = cached
        return cached

    def _rail_derivatives(self, result, forces) -> _RailDerivatives:
        """Forward differences of the batched evaluation with rail perturbations."""
        s = self.system
        n_ws, n_dof = s.wheelset_count, DOFS_PER_WHEELSET
        first = 1 + 2 * n_dof
        wheels = 2 * n_ws
        index = self._rail_index()
        d_gen = (forces[first:] - forces[0][None]) / index.rail_steps[:, None, None]  # (8, n_ws, 5)
        out = {}
        rail_force = np.asarray(result.rail_force)                       # (batch, n_ws, 2, 3)
        for component, axis in (("lateral", 1), ("vertical", 2)):
            load = rail_force[..., axis]                                  # (batch, n_ws, 2)
            d_load = (load[1:] - load[0][None]) / index.steps[:, None, None]
            load_u = np.zeros((wheels, s.size))
            load_v = np.zeros((wheels, s.size))
            # [wheel (w, side), dof (w, i)] = d_load[i, w, side]
            load_u[index.wheel_rows, index.dof_cols] = np.transpose(d_load[:n_dof], (1, 2, 0))
            load_v[index.wheel_rows, index.dof_cols] = np.transpose(d_load[n_dof:2 * n_dof], (1, 2, 0))
            # [wheel (w, out), (quantity, wheel (w, side))] = d_load[first-1 + 2 quantity + side, w, out]
            load_rail = np.zeros((wheels, len(RAIL_QUANTITIES) * wheels))
            load_rail[index.block_rows, index.block_cols] = np.transpose(
                d_load[first - 1:].reshape(len(RAIL_QUANTITIES), 2, n_ws, 2), (0, 2, 3, 1))
            out[component] = (load[0].ravel(), load_u, load_v, load_rail)
        # [dof (w, i), (quantity, wheel (w, side))] = d_gen[2 quantity + side, w, i]
        generalised_rail = np.zeros((s.size, len(RAIL_QUANTITIES) * wheels))
        generalised_rail[index.gen_rows, index.gen_cols] = np.transpose(
            d_gen.reshape(len(RAIL_QUANTITIES), 2, n_ws, n_dof), (0, 2, 3, 1))
        return _RailDerivatives(out["lateral"], out["vertical"], generalised_rail)

    def _rail_index(self) -> _RailIndex:
        """Scatter indices of :meth:`_rail_derivatives` (built once)."""
        if self._rail_index_cache is not None:
            return self._rail_index_cache
        s = self.system
        n_ws, n_dof, n_q = s.wheelset_count, DOFS_PER_WHEELSET, len(RAIL_QUANTITIES)
        wheels = 2 * n_ws
        wheel = np.arange(wheels).reshape(n_ws, 2)
        w, side, i = np.meshgrid(np.arange(n_ws), np.arange(2), np.arange(n_dof), indexing="ij")
        wheel_rows, dof_cols = wheel[w, side], s.wheelset_dofs[w, i]          # (n_ws, 2, 5)
        qq, w, out, side = np.meshgrid(np.arange(n_q), np.arange(n_ws), np.arange(2), np.arange(2),
                                       indexing="ij")                         # (n_q, n_ws, 2, 2)
        block_rows, block_cols = wheel[w, out], qq * wheels + wheel[w, side]
        qq, w, i, side = np.meshgrid(np.arange(n_q), np.arange(n_ws), np.arange(n_dof), np.arange(2),
                                     indexing="ij")                           # (n_q, n_ws, 5, 2)
        gen_rows, gen_cols = s.wheelset_dofs[w, i], qq * wheels + wheel[w, side]
        steps = np.concatenate([JACOBIAN_STEPS, np.repeat(RAIL_JACOBIAN_STEPS, 2)])
        self._rail_index_cache = _RailIndex(steps, steps[2 * n_dof:], wheel_rows, dof_cols,
                                            block_rows, block_cols, gen_rows, gen_cols)
        return self._rail_index_cache

    # --- start ------------------------------------------------------------------------

    def initialize(self, lateral_displacement=None, yaw=None, lateral_velocity=None) -> None:
        """Static equilibrium (Newton from the linear static state on the Hertz
        compressions of the lever-rule loads) with the wheelsets held laterally and in yaw
        (as ``RigidBodyTrain.static_state``) at the optional disturbances
        ``lateral_displacement`` and ``yaw`` [m, rad] (per wheelset, scalars broadcast;
        default 0); then the wheelsets are released, with ``lateral_velocity`` [m/s]."""
        s = self.system
        compression = self.contact.static_vertical_compression(
            np.asarray(s.static_wheel_loads).reshape(s.wheelset_count, 2))
        compression = compression + self.rail_state(self.time, self.position).vertical
        held = {0: lateral_displacement, 3: yaw}
        self.u = self._static(compression, {k: 0.0 if v is None else v for k, v in held.items()})
        self.v = np.zeros(s.size)
        if lateral_velocity is not None:
            self.v[s.wheelset_dofs[:, 0]] += lateral_velocity
        contact, result = self.contact_forces(self.u, self.v, self.time, self.position)
        rhs = self.frame_loads(self.time) + contact - s.damping @ self.v - s.stiffness @ self.u
        self.a = scipy.linalg.solve(s.mass, rhs, assume_a="pos")
        self.last_contact = result
        if self.track is not None:
            P_y, P_z = self.track.maps()
            self.track_forces = (P_z @ result.rail_force[..., 2].ravel()
                                 + P_y @ result.rail_force[..., 1].ravel())

    def set_static_rail(self, displacement, vertical_map, lateral_map=None) -> None:
        """The track's static deflection at its contact points (before :meth:`initialize`;
        the vehicle then rests on it), with the points' maps (:class:`TrackCompliance`)."""
        p = np.asarray(vertical_map).shape[0]
        displacement = np.asarray(displacement, dtype=float)
        self.track = TrackCompliance(displacement.copy(), np.zeros(p), np.zeros((p, p)),
                                     np.zeros((p, p)), vertical_map, lateral_map)
        self._set_elastic_rail(np.zeros(p))

    def _static(self, compression, held: dict):
        """Newton on K u = G + F_frame + Q(u, 0) (spin DOFs and the ``held`` wheelset DOFs
        {index: value} fixed) from the linear static state on the Hertz compressions."""
        s = self.system
        w = s.wheelset_dofs
        if s.static_state_of is not None:
            u = np.array(s.static_state_of(compression.ravel()), dtype=float)
        else:
            u = np.zeros(s.size)
            b = 0.5 * float(np.sum(np.abs(self.contact.centred_lateral)))
            u[w[:, 1]] = 0.5 * (compression[:, 0] + compression[:, 1])
            u[w[:, 2]] = (compression[:, 1] - compression[:, 0]) / (2 * b)
        fixed = [w[:, 4]]
        for index, value in held.items():
            u[w[:, index]] = value
            fixed.append(w[:, index])
        pose = self.contact.table.evaluate(u[w[:, 0]])      # the rigid pose of each shift
        u[w[:, 1]] += pose.vertical_position
        u[w[:, 2]] += pose.roll_angle
        free = np.setdiff1d(np.arange(s.size), np.concatenate(fixed))
        loads = self.frame_loads(0.0)
        v0 = np.zeros(s.size)
        for _ in range(50):
            q, _, k_q, _ = self.contact_forces(u, v0, 0.0, self.position, jacobian=True)
            residual = loads + q - s.stiffness @ u
            error = float(np.max(np.abs(residual[free])))
            if error <= self.tolerance * self.force_scale:
                return u
            jac = (s.stiffness - k_q)[np.ix_(free, free)]
            u[free] += np.linalg.lstsq(jac, residual[free], rcond=None)[0]
        raise NewtonFailure(f"static equilibrium not found (residual {error:.3g} N)")

    def quasi_static(self, lateral_guess=None) -> None:
        """Steady state at constant speed (quasi-static curving): K u = G + F_frame +
        Q(u, v) with every velocity zero except the wheelset spin rates β̇, which are
        unknowns too (each axle turns at the rate that makes its creep torque vanish).
        Newton on (u without the spin angles, β̇) from the static state, the wheelsets
        first at ``lateral_guess`` [m] (default 0)."""
        s = self.system
        self.initialize(lateral_displacement=lateral_guess)
        w = s.wheelset_dofs
        spin = w[:, 4]
        free = np.setdiff1d(np.arange(s.size), spin)
        u, v = self.u.copy(), np.zeros(s.size)
        loads = self.frame_loads(self.time)
        for _ in range(60):
            q, result, k_q, c_q = self.contact_forces(u, v, self.time, self.position, jacobian=True)
            residual = loads + q - s.stiffness @ u
            error = float(np.max(np.abs(residual)))
            if error <= self.tolerance * self.force_scale:
                break
            jac = np.hstack([(s.stiffness - k_q)[:, free], -c_q[:, spin]])
            step = np.linalg.lstsq(jac, residual, rcond=None)[0]
            u[free] += step[:free.size]
            v[spin] += step[free.size:]
        else:
            raise NewtonFailure(f"quasi-static state not found (residual {error:.3g} N)")
        self.u, self.v, self.a = u, v, np.zeros(s.size)
        self.last_contact = result

    # --- stepping -----------------------------------------------------------------------

    def step(self) -> None:
        """t_n → t_{n+1}: Newmark (β = 1/4, γ = 1/2) with Newton on u_{n+1}.  If Newton
        fails (e.g. at a jump of the contact point onto the flange) the step is retried
        as two half steps, down to 1/16 of the step; then :class:`NewtonFailure`."""
        self._advance(self.h, depth=0)

    MAX_STEP_HALVINGS = 4

    def _advance(self, h: float, depth: int) -> None:
        if self.track is not None:       # the track's compliance is for the whole step
            self._coupled_newmark(h)
            return
        try:
            self._newmark(h)
        except NewtonFailure:
            if depth >= self.MAX_STEP_HALVINGS:
                raise
            self._advance(0.5 * h, depth + 1)
            self._advance(0.5 * h, depth + 1)

    def _newmark_start(self, h: float):
        """What a Newmark step of length h starts from: t_{n+1}, the position then, the
        parts of u_{n+1} and u̇_{n+1} known at t_n (ü_{n+1} = c1·(u_{n+1} − base_u),
        u̇_{n+1} = base_v + hγ·ü_{n+1}), the loads at t_{n+1}, the predictor of u_{n+1},
        and c1 = 1/(βh²), c2 = γ/(βh)."""
        beta, gamma = NEWMARK_BETA, NEWMARK_GAMMA
        t1 = self.time + h
        position1 = self.position + h * 0.5 * (float(self.speed_of(self.time)) + float(self.speed_of(t1)))
        u0, v0, a0 = self.u, self.v, self.a
        base_u = u0 + h * v0 + h * h * (0.5 - beta) * a0
        base_v = v0 + h * (1 - gamma) * a0
        u1 = u0 + h * v0 + 0.5 * h * h * a0
        return t1, position1, base_u, base_v, self.frame_loads(t1), u1, 1.0 / (beta * h * h), gamma / (beta * h)

    def _newmark(self, h: float) -> None:
        s = self.system
        gamma = NEWMARK_GAMMA
        t1, position1, base_u, base_v, loads, u1, c1, c2 = self._newmark_start(h)
        for iteration in range(1, self.max_iterations + 1):
            self.iterations = iteration
            a1 = (u1 - base_u) * c1
            v1 = base_v + h * gamma * a1
            if iteration == 1:      # the predictor is not the solution: the Jacobian at once
                q, result, k_q, c_q = self.contact_forces(u1, v1, t1, position1, jacobian=True)
            else:                   # the residual first; the Jacobian only if not converged
                q, result = self.contact_forces(u1, v1, t1, position1)
            residual = loads + q - s.mass @ a1 - s.damping @ v1 - s.stiffness @ u1
            error = float(np.max(np.abs(residual)))
            if error <= self.tolerance * self.force_scale:
                break
            if iteration > 1:
                q, result, k_q, c_q = self.contact_forces(u1, v1, t1, position1, jacobian=True)
            jac = c1 * s.mass + c2 * (s.damping - c_q) + (s.stiffness - k_q)
            update = scipy.linalg.solve(jac, residual, check_finite=False)
            u1 = u1 + update
            if float(np.max(np.abs(update))) <= self.displacement_tolerance:
                a1 = (u1 - base_u) * c1
                v1 = base_v + h * gamma * a1
                _, result = self.contact_forces(u1, v1, t1, position1)
                break
        else:
            raise NewtonFailure(f"Newton did not converge at t = {t1:.6g} s (position "
                                f"{position1:.3f} m, step {h:.3g} s) in {self.max_iterations} "
                                f"iterations: residual {error:.3g} N > "
                                f"{self.tolerance * self.force_scale:.3g} N")
        self.u, self.v, self.a = u1, v1, a1
        self.time, self.position = t1, position1
        self.last_contact = result

    def _coupled_newmark(self, h: float) -> None:
        """One step on the flexible track of :attr:`track`: Newton on (u_{n+1}, f) with

            R_u = G + F_frame + Q(u, u̇, r(f)) − M ü − C u̇ − K u = 0
            R_f = f − P·Q_z(u, u̇, r(f)) = 0,      r(f) = Pᵀ(r_free + S·f)

        (Q_z: each wheel's vertical force on its rail; r, ṙ at the wheels from the track's
        compliance), i.e. the vehicle, the wheel–rail contact and the track in one system
        (Xu 2022 Eq. 6–7 solved exactly)."""
        s, track = self.system, self.track
        assert track is not None
        gamma = NEWMARK_GAMMA
        t1, position1, base_u, base_v, loads, u1, c1, c2 = self._newmark_start(h)
        P_y, P_z = track.maps()
        n, p = s.size, P_z.shape[0]
        f = np.array(self.track_forces if self.track_forces.size == p else np.zeros(p), dtype=float)
        # ∂(rail motion at the wheels)/∂f, the quantities of RAIL_QUANTITIES stacked
        of_f = np.vstack([P_z.T @ track.compliance, P_z.T @ track.rate_compliance,
                          P_y.T @ track.compliance, P_y.T @ track.rate_compliance])
        dynamic = c1 * s.mass + c2 * s.damping + s.stiffness
        residual = np.zeros(n + p)
        error = math.inf
        errors = []
        accepted = None          # (u, f, update, error) of the last point Newton stepped from
        fraction = 1.0
        for iteration in range(1, self.max_iterations + 1):
            self.iterations = iteration
            a1 = (u1 - base_u) * c1
            v1 = base_v + h * gamma * a1
            self._set_elastic_rail(f)
            # the Jacobian batch holds the residual's evaluation as its first entry: in the
            # first iteration (the predictor is not the solution) it is evaluated at once,
            # later the residual alone first and the Jacobian only if not converged (the
            # same numbers either way: the batch entries are evaluated independently)
            jacobian = iteration == 1
            q, result, *derivatives = self.contact_forces(u1, v1, t1, position1, jacobian=jacobian,
                                                          rail_jacobian=jacobian)
            rail_force = result.rail_force
            residual[:n] = loads + q - s.mass @ a1 - s.damping @ v1 - s.stiffness @ u1
            residual[n:] = f - P_z @ rail_force[..., 2].ravel() - P_y @ rail_force[..., 1].ravel()
            error = float(np.max(np.abs(residual)))
            errors.append(error)
            if error <= self.tolerance * self.force_scale:
                break
            if accepted is not None and error > accepted[3] and fraction > BACKTRACK_LIMIT:
                # the full Newton step made things worse (a contact point jumping onto the
                # flange, a wheel lifting): back along it (backtracking line search)
                fraction *= 0.5
                u1 = accepted[0] + fraction * accepted[2][:n]
                f = accepted[1] + fraction * accepted[2][n:]
                continue
            if not jacobian:
                q, result, *derivatives = self.contact_forces(u1, v1, t1, position1, jacobian=True,
                                                              rail_jacobian=True)
            k_q, c_q, rail = derivatives
            lateral, vertical = rail.lateral, rail.vertical
            update = solve_bordered(
                k_q + c2 * c_q - dynamic,
                rail.generalised_rail @ of_f,
                -(P_z @ (vertical[1] + c2 * vertical[2]) + P_y @ (lateral[1] + c2 * lateral[2])),
                np.eye(p) - (P_z @ vertical[3] + P_y @ lateral[3]) @ of_f,
                -residual, self.vehicle_blocks)
            accepted, fraction = (u1, f, update, error), 1.0
            u1 = u1 + update[:n]
            f = f + update[n:]
            if float(np.max(np.abs(update[:n]))) <= self.displacement_tolerance:
                a1 = (u1 - base_u) * c1
                v1 = base_v + h * gamma * a1
                self._set_elastic_rail(f)
                _, result = self.contact_forces(u1, v1, t1, position1)
                break
        else:
            raise NewtonFailure(f"coupled Newton did not converge at t = {t1:.6g} s (position "
                                f"{position1:.3f} m) in {self.max_iterations} iterations: "
                                f"residual {error:.3g} N > {self.tolerance * self.force_scale:.3g} N "
                                f"(residuals {', '.join(f'{e:.3g}' for e in errors[-6:])})")
        self.u, self.v, self.a = u1, v1, a1
        self.time, self.position = t1, position1
        self.last_contact = result
        self.track_forces = f

    def _set_elastic_rail(self, forces) -> None:
        """The rails at the wheels for point forces f: r = r_free + S·f mapped back."""
        track = self.track
        assert track is not None
        P_y, P_z = track.maps()
        r = track.free_displacement + track.compliance @ forces
        r_dot = track.free_velocity + track.rate_compliance @ forces
        self.elastic_rail[...] = (P_z.T @ r).reshape(-1, 2)
        self.elastic_rail_velocity[...] = (P_z.T @ r_dot).reshape(-1, 2)
        self.elastic_rail_lateral[...] = (P_y.T @ r).reshape(-1, 2)
        self.elastic_rail_lateral_velocity[...] = (P_y.T @ r_dot).reshape(-1, 2)

    # --- outputs ------------------------------------------------------------------------

    def wheelset_values(self, index: int) -> np.ndarray:
        """DOF ``index`` (0 y, 1 z, 2 roll, 3 yaw, 4 spin) of every wheelset."""
        return self.u[self.system.wheelset_dofs[:, index]]

    def run(self, duration: float, record_every: int = 1,
            recorders: dict | None = None) -> dict[str, np.ndarray]:
        """Step for ``duration`` [s]; every ``record_every`` steps store the time, the
        position, the speed, the wheelset lateral displacement and yaw, the wheel loads Q
        and guiding forces Y, and what ``recorders`` (name → callable(sim) → array) give."""
        steps = int(round(duration / self.h))
        if steps < 1:
            raise ValueError(f"duration = {duration!r} s is shorter than one time step ({self.h} s)")
        channels: dict[str, Callable] = {
            "time": lambda sim: np.array([sim.time]),
            "position": lambda sim: np.array([sim.position]),
            "speed": lambda sim: np.array([sim.speed_of(sim.time)]),
            "wheelset_lateral_displacement": lambda sim: sim.wheelset_values(0),
            "wheelset_yaw": lambda sim: sim.wheelset_values(3),
            "wheel_vertical_force": lambda sim: sim.last_contact.rail_force[..., 2].ravel(),
            "wheel_lateral_force": lambda sim: sim.last_contact.rail_force[..., 1].ravel(),
            **(recorders or {})}
        records: dict[str, list] = {name: [] for name in channels}

        def record():
            for name, channel in channels.items():
                records[name].append(np.atleast_1d(channel(self)).astype(float))

        record()
        for n in range(1, steps + 1):
            self.step()
            if n % record_every == 0:
                record()
        return {name: np.squeeze(np.array(values), axis=1) if np.array(values).shape[1] == 1
                else np.array(values) for name, values in records.items()}


def uncoupled_blocks(system: WheelsetSystem) -> list[np.ndarray]:
    """The DOF sets of the train that no mass, damping or stiffness term (nor a
    wheelset's contact) joins: one per car of a train without couplers, found as the
    connected components of the matrices' pattern."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components
    pattern = (np.abs(system.mass) + np.abs(system.damping) + np.abs(system.stiffness)) > 0
    for dofs in system.wheelset_dofs:
        pattern[np.ix_(dofs, dofs)] = True
    count, label = connected_components(csr_matrix(pattern), directed=False)
    return [np.flatnonzero(label == k) for k in range(count)]


def solve_bordered(a, b, c, d, rhs, blocks: list[np.ndarray]) -> np.ndarray:
    """Solve [[A, B], [C, D]]·x = rhs with A block diagonal on ``blocks`` (the vehicle
    DOFs of each car; B, C couple them to the track points, D the points): the points'
    Schur complement (D − C·A⁻¹·B)·x_p = r_p − C·A⁻¹·r_u, then x_u = A⁻¹(r_u − B·x_p).
    The same solution as the dense solve, for the cost of the cars' blocks and of the
    points, not of the whole train (8 cars: 304 + 128 unknowns)."""
    n = a.shape[0]
    r_u, r_p = rhs[:n], rhs[n:]
    if len(blocks) == 1 and blocks[0].size == n:     # one car: no gather and scatter
        block = np.linalg.solve(a, np.column_stack([b, r_u]))
        inverse_b, inverse_r = block[:, :-1], block[:, -1]
    else:
        inverse_b = np.empty_like(b)
        inverse_r = np.empty(n)
        for dofs in blocks:
            block = np.linalg.solve(a[np.ix_(dofs, dofs)], np.column_stack([b[dofs], r_u[dofs]]))
            inverse_b[dofs] = block[:, :-1]
            inverse_r[dofs] = block[:, -1]
    x_p = np.linalg.solve(d - c @ inverse_b, r_p - c @ inverse_r)
    return np.concatenate([inverse_r - inverse_b @ x_p, x_p])


@dataclass
class _RailDerivatives:
    """Each wheel's lateral and vertical force on its rail with their derivatives:
    ``lateral``/``vertical`` = (force (2 n_ws,), ∂/∂u (2 n_ws × n), ∂/∂u̇, ∂/∂(the rail
    quantities at the wheels) (2 n_ws × 4·2 n_ws: the quantities of RAIL_QUANTITIES side by
    side, a 2 × 2 block per wheelset in each)), and ``generalised_rail`` ∂(generalised
    forces)/∂(the rail quantities) (n × 4·2 n_ws, the same columns)."""

    lateral: tuple
    vertical: tuple
    generalised_rail: np.ndarray


@dataclass
class _Perturbations:
    """Offsets of a batched contact evaluation (:meth:`NonlinearVehicleSimulation._perturbations`)."""

    q: np.ndarray                 # (batch, n_ws, 5)
    q_dot: np.ndarray             # (batch, n_ws, 5)
    rail: list                    # per rail quantity (batch, n_ws, 2)


@dataclass
class _RailIndex:
    """Steps and scatter indices of :meth:`NonlinearVehicleSimulation._rail_derivatives`."""

    steps: np.ndarray             # every perturbation's step (10 + 8)
    rail_steps: np.ndarray        # the rail perturbations' (8)
    wheel_rows: np.ndarray
    dof_cols: np.ndarray
    block_rows: np.ndarray
    block_cols: np.ndarray
    gen_rows: np.ndarray
    gen_cols: np.ndarray


def _first(result: WheelsetContactResult) -> WheelsetContactResult:
    """The unperturbed entry of a batched contact result."""
    return WheelsetContactResult(*(np.asarray(getattr(result, name))[0] for name in (
        "generalised_force", "normal_force", "rail_force", "creepage", "creep_force",
        "lateral_shift", "flange_normal_force")))


def oscillation_amplitude(signal, time, window: float) -> tuple[float, float]:
    """(amplitude, frequency) of the last ``window`` seconds of a signal: half the
    peak-to-peak and the zero-crossing frequency about the mean (nan if none)."""
    signal, time = np.asarray(signal, float), np.asarray(time, float)
    last = time >= time[-1] - window
    part = signal[last] - np.mean(signal[last])
    amplitude = 0.5 * float(np.ptp(part))
    crossings = np.nonzero(np.diff(np.signbit(part)))[0]
    if crossings.size < 3:
        return amplitude, math.nan
    t_cross = time[last][crossings]
    return amplitude, float((crossings.size - 1) / (2.0 * (t_cross[-1] - t_cross[0])))


__all__ = ["NewtonFailure", "NonlinearVehicleSimulation", "RailMotion", "RailState",
           "TrackCompliance", "WheelsetSystem", "combined_rail_map", "oscillation_amplitude",
           "two_rail_maps"]
