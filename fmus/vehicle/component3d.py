"""The nonlinear 3-D train as a component (see :mod:`fmus.component`): the interface of
the 3-D vehicle FMU.

The vehicle owns the wheel–rail contact (profiles → geometry table → Hertz → creep,
``fmus.contact.wheelset_contact``) and the 3-D irregularity (the virtual DOF of Eq. 6–7);
a flexible track offers its side condensed onto the contact points, so that the contact
is solved exactly in one pass (``fmus.vehicle.dynamics3d.TrackCompliance``), the mirror of
the vertical vehicle's wheel compliance.

Configuration (build-time, JSON in the FMU)::

    {"parameters": {...RigidVehicleParameters...},   # default: the Chinese car;
                                                     # vehicle_parameters(preset) for others
     "count": 1, "spacing": null, "leading_center_position": 15.0, "speed": 25.0,
     "time_step": 1e-4,
     "contact": {...WheelRailContactSettings...},
     "irregularity": {...fmus.track.irregularity3d.make_irregularity_3d spec...},
     "track": "rigid",                      # or "combined": a vertical track, one combined
                                            # rail, a contact point per wheelset; or
                                            # "two_rails": a 3-D track, a lateral and a
                                            # vertical point per wheel
     "tolerance": 1e-8}

Interface (n_ws = 4 per vehicle wheelsets; k = n_ws contact points on a "combined" track,
k = 4 n_ws on "two_rails" (point 2w: wheel w's lateral, 2w + 1: its vertical); n_v
vehicles)::

    inputs      free_rail_displacement[k], free_rail_velocity[k]   the track's force-free
                    rail motion under the points at t+h (down +)
                rail_compliance[k*k], rail_rate_compliance[k*k]     its compliance there
                initial_rail_displacement[k]   (initialization) the rail at rest
    outputs     wheel_position[k], next_wheel_position[k]  the points at t and t+h
                contact_force[k]          force on the rail at each point at t (down +,
                                          lateral points: to the right +)
                static_wheel_load[k]      (also in initialization)
                wheel_vertical_force[2 n_ws], wheel_lateral_force[2 n_ws],
                wheel_longitudinal_force[2 n_ws]   Q, Y, T on each rail (left, right)
                derailment_quotient[2 n_ws]        Y/Q
                wheelset_lateral_displacement[n_ws], wheelset_yaw[n_ws]
                carbody_lateral_acceleration[n_v], carbody_acceleration[n_v] (vertical)

On a "rigid" track there are no rail inputs, k = n_ws still names the wheelsets and
``contact_force`` is each wheelset's total vertical force.
"""
from __future__ import annotations

import numpy as np

from ..component import Component
from ..contact.wheelset_contact import WheelRailContactSettings
from ..fem.elements import check_positive
from ..track.irregularity3d import make_irregularity_3d
from .dynamics3d import (
    NonlinearVehicleSimulation,
    RailMotion,
    WheelsetSystem,
    combined_rail_map,
    two_rail_maps,
)
from .rigid3d import RigidBodyTrain, RigidVehicleParameters

VEHICLE_PRESETS = {"chinese_high_speed_car": RigidVehicleParameters.chinese_high_speed_car,
                   "manchester_benchmark": RigidVehicleParameters.manchester_benchmark}
TRACK_INTERFACES = ("rigid", "combined", "two_rails")


def vehicle_parameters(spec) -> RigidVehicleParameters:
    """A preset name or a table of :class:`RigidVehicleParameters` values."""
    if isinstance(spec, str):
        if spec not in VEHICLE_PRESETS:
            raise ValueError(f"vehicle = {spec!r} is not one of {list(VEHICLE_PRESETS)} "
                             "(or give a table of parameter values)")
        return VEHICLE_PRESETS[spec]()
    return RigidVehicleParameters.from_dict(spec)


def _resolve_path(spec, resources):
    """A measured profile's relative path is inside the FMU's resources."""
    if not spec or spec.get("kind") != "measured" or resources is None:
        return spec
    from pathlib import Path
    spec = dict(spec)
    if not Path(spec["path"]).is_absolute():
        spec["path"] = str(Path(resources) / spec["path"])
    return spec


class Vehicle3DComponent(Component):
    kind = "vehicle"
    parameter_class = RigidVehicleParameters

    def __init__(self, config: dict, resources=None):
        super().__init__()
        self.config = c = dict(config)
        parameters = RigidVehicleParameters.from_dict(c.get("parameters"))
        count = c.get("count", 1)
        if isinstance(count, bool) or int(count) != count or count < 1:
            raise ValueError(f"count = {count!r} is outside the allowed range: an integer >= 1")
        speed = check_positive("speed", c.get("speed", 25.0))
        self.time_step = check_positive("time_step", c.get("time_step", 1e-4))
        interface = c.get("track", "rigid")
        if interface not in TRACK_INTERFACES:
            raise ValueError(f"track = {interface!r} is not one of {list(TRACK_INTERFACES)}")
        self.flexible = interface != "rigid"
        lead = float(c.get("leading_center_position", 0.0))
        train = RigidBodyTrain([parameters] * int(count), speed, lead, c.get("spacing"))
        self.train = train
        system = WheelsetSystem.from_train(train)
        contact = WheelRailContactSettings.from_dict(c.get("contact")).build(parameters.rolling_radius)
        irregularity = make_irregularity_3d(_resolve_path(c.get("irregularity"), resources))
        self.simulation = NonlinearVehicleSimulation(
            system, contact, self.time_step, speed, rails=RailMotion(irregularity),
            start_position=lead, tolerance=float(c.get("tolerance", 1e-8)))
        n_ws, n_v = system.wheelset_count, train.vehicle_count
        if interface == "two_rails":
            self.lateral_map, self.vertical_map = two_rail_maps(n_ws)
        else:
            self.vertical_map = combined_rail_map(n_ws)
            self.lateral_map = np.zeros_like(self.vertical_map)
        k = self.vertical_map.shape[0]
        # the wheelset of each point (its position along the track)
        self.point_wheelset = np.argmax(self.vertical_map + self.lateral_map, axis=1) // 2
        starts = dict(c.get("input_start_values") or {})
        loads = self.vertical_map @ np.asarray(system.static_wheel_loads, dtype=float)
        if self.flexible:
            for name, size, unit, text, initial in (
                    ("free_rail_displacement", k, "m", "the track's force-free rail displacement "
                                                      "under each point at t+h (down +)", False),
                    ("free_rail_velocity", k, "m/s", "the track's force-free rail velocity "
                                                     "at t+h", False),
                    ("rail_compliance", k * k, "m/N", "the track's compliance S_t at the points "
                                                      "for this step (row-major k x k)", False),
                    ("rail_rate_compliance", k * k, "m/(N.s)", "the track's rate compliance "
                                                               "(row-major k x k)", False),
                    ("initial_rail_displacement", k, "m", "rail displacement at rest, read in "
                                                          "initialization", True)):
                self.declare(name, size, unit, "input", text, start=starts.get(name, 0.0),
                             initial=initial)
        for name, size, unit, text in (
                ("wheel_position", k, "m", "contact point position along the track at t"),
                ("next_wheel_position", k, "m", "contact point position at t+h"),
                ("contact_force", k, "N", "vertical force on the rail at each point (down +)"),
                ("static_wheel_load", k, "N", "static vertical force at each point"),
                ("wheel_vertical_force", 2 * n_ws, "N", "Q: vertical force on each rail "
                                                        "(left, right per wheelset; down +)"),
                ("wheel_lateral_force", 2 * n_ws, "N", "Y: lateral force on each rail "
                                                       "(towards the right +)"),
                ("wheel_longitudinal_force", 2 * n_ws, "N", "T: longitudinal force on each rail"),
                ("derailment_quotient", 2 * n_ws, "1", "Y/Q of each wheel"),
                ("wheelset_lateral_displacement", n_ws, "m", "wheelset lateral displacement "
                                                             "(right +)"),
                ("wheelset_yaw", n_ws, "rad", "wheelset yaw angle (nose right +)"),
                ("carbody_lateral_acceleration", n_v, "m/s2", "car body lateral acceleration"),
                ("carbody_acceleration", n_v, "m/s2", "car body vertical acceleration "
                                                               "(down +)")):
            self.declare(name, size, unit, "output", text)
        self.finish_declaration()
        self["static_wheel_load"][...] = loads
        self["contact_force"][...] = loads
        self._write_positions()

    # --- life cycle ---------------------------------------------------------------------
    def _positions(self, time: float) -> np.ndarray:
        sim = self.simulation
        return sim.position + float(sim.speed_of(time)) * (time - sim.time) + \
            sim.system.wheelset_offsets[self.point_wheelset]

    def _write_positions(self) -> None:
        sim = self.simulation
        self["wheel_position"][...] = sim.position + sim.system.wheelset_offsets[self.point_wheelset]
        self["next_wheel_position"][...] = self._positions(sim.time + self.time_step)

    def initialize(self) -> None:
        sim = self.simulation
        if self.flexible:
            sim.set_static_rail(self["initial_rail_displacement"], self.vertical_map,
                                self.lateral_map)
        sim.initialize()

    def step(self, time: float, step: float) -> None:
        sim = self.simulation
        if self.flexible:
            k = self["contact_force"].size
            track = sim.track
            assert track is not None
            track.free_displacement = self["free_rail_displacement"].copy()
            track.free_velocity = self["free_rail_velocity"].copy()
            track.compliance = self["rail_compliance"].reshape(k, k).copy()
            track.rate_compliance = self["rail_rate_compliance"].reshape(k, k).copy()
        sim.step()

    def degrees_of_freedom(self) -> int:
        return int(self.simulation.system.size)

    def write_outputs(self) -> None:
        sim = self.simulation
        s = sim.system
        self._write_positions()
        result = sim.last_contact
        assert result is not None
        rail_force = np.asarray(result.rail_force)                  # (n_ws, 2, 3)
        vertical = rail_force[..., 2].ravel()
        self["contact_force"][...] = (sim.track_forces if self.flexible else
                                      self.vertical_map @ vertical
                                      + self.lateral_map @ rail_force[..., 1].ravel())
        self["wheel_vertical_force"][...] = vertical
        self["wheel_lateral_force"][...] = rail_force[..., 1].ravel()
        self["wheel_longitudinal_force"][...] = rail_force[..., 0].ravel()
        with np.errstate(divide="ignore", invalid="ignore"):
            self["derailment_quotient"][...] = np.where(vertical > 0, rail_force[..., 1].ravel()
                                                        / np.where(vertical > 0, vertical, 1.0), 0.0)
        self["wheelset_lateral_displacement"][...] = sim.wheelset_values(0)
        self["wheelset_yaw"][...] = sim.wheelset_values(3)
        carbody = s.names["carbody"]
        self["carbody_lateral_acceleration"][...] = sim.a[carbody[:, 1]]
        self["carbody_acceleration"][...] = sim.a[carbody[:, 2]]

    def snapshot(self):
        sim = self.simulation
        return (sim.u.copy(), sim.v.copy(), sim.a.copy(), sim.time, sim.position,
                sim.track_forces.copy(), sim.elastic_rail.copy(), sim.elastic_rail_velocity.copy(),
                sim.elastic_rail_lateral.copy(), sim.elastic_rail_lateral_velocity.copy(),
                sim.last_contact)

    def restore(self, snapshot) -> None:
        sim = self.simulation
        (sim.u, sim.v, sim.a, sim.time, sim.position, forces, rail, rail_rate, lateral,
         lateral_rate, sim.last_contact) = snapshot
        sim.u, sim.v, sim.a = sim.u.copy(), sim.v.copy(), sim.a.copy()
        sim.track_forces = forces.copy()
        sim.elastic_rail[...] = rail
        sim.elastic_rail_velocity[...] = rail_rate
        sim.elastic_rail_lateral[...] = lateral
        sim.elastic_rail_lateral_velocity[...] = lateral_rate

    def describe(self) -> str:
        t = self.train
        return (f"{t.vehicle_count} 3-D vehicle(s) (38 DOF each), {t.wheelset_count} wheelsets, "
                f"track {'combined (flexible)' if self.flexible else 'rigid'}, speed {t.speed} m/s")


__all__ = ["Vehicle3DComponent", "vehicle_parameters", "VEHICLE_PRESETS"]
