"""CTR teleoperation scenarios (``[scenario] kind = "ctr"``): parsing, building, running.

The file format is documented in :mod:`flexteleop.onedof.scenario` (the loader of
both kinds) and ``docs/scenarios.md``. Parsing validates every key (through the shared
:class:`~flexteleop.scenarios._reader.ScenarioReader`) and builds the immutable
:class:`CtrScenario`; :meth:`CtrScenario.build` makes fresh plant, sensor, master and
controller objects for one run, so a scenario can be run any number of times.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike

from flexteleop.core.progress import Progress
from flexteleop.core.registry import Registry
from flexteleop.ctr.plant import CtrSlave, JointDynamics, MasslessJoints, RodMethod
from flexteleop.ctr.simulate import CtrSimulationResult, check_run_size, simulate_ctr_teleop
from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.mechanics.tubes.pair import JointLimits, PairTube, TubePair
from flexteleop.operators import OperatorForce
from flexteleop.scenarios import SCENARIO_KINDS
from flexteleop.scenarios._reader import ScenarioReader, read_operator, scenario_kind
from flexteleop.spatial.controllers import (
    ConventionalCtrController,
    CtrGains,
    PositionExchangeCtrController,
)
from flexteleop.spatial.environment import (
    CtrFreeSpace,
    InclusionStiffness,
    PlaneTissue,
    SphereTissue,
)
from flexteleop.spatial.interfaces import Array, CtrController, Environment, Master
from flexteleop.spatial.master import DynamicMaster, PositionSourceMaster, step_trajectory
from flexteleop.spatial.metrics import settling_time
from flexteleop.spatial.sensor import MIN_STATIONS_PAIR as MIN_STATIONS
from flexteleop.spatial.sensor import BackboneShapeSensor

__all__ = [
    "CTR_CONTROLLERS",
    "resolve_ctr_controller",
    "FIG11_COLUMNS",
    "CtrRunMetrics",
    "CtrScenario",
    "CtrSetup",
    "DynamicMasterSpec",
    "SensorSpec",
    "StepMasterSpec",
    "WaypointMasterSpec",
    "ctr_result_columns",
    "ctr_run_metrics",
    "parse_ctr_scenario",
    "waypoint_trajectory",
]

#: Controller names of ``[controller] name``.
#: CTR controller name -> class, built as ``cls(pair, gains, rate_hz=..., **options)``. A
#: scenario may also name a user's class as ``package.module:ClassName``.
CTR_CONTROLLERS: Registry[type] = Registry("CTR controller")
CTR_CONTROLLERS.add("proposed", PositionExchangeCtrController)
CTR_CONTROLLERS.add("conventional", ConventionalCtrController)


def resolve_ctr_controller(name: str) -> type:
    """The CTR controller class named by a registered name or ``package.module:ClassName``
    (:meth:`Registry.resolve_class <flexteleop.core.registry.Registry.resolve_class>`).

    Raises
    ------
    UnknownNameError
        Unknown name, or a path that does not import to a class.
    """
    return CTR_CONTROLLERS.resolve_class(name)


#: Tube-pair presets of ``[tubes] preset``.
TUBE_PRESETS = ("paper_sec4e",)
#: Columns of the paper's Fig. 11 table (the first columns of :func:`ctr_result_columns`).
FIG11_COLUMNS = ("t_s", "p_x_m", "p_y_m", "p_z_m", "q_x_m", "q_y_m", "q_z_m",
                 "theta1_rad", "theta2_rad", "l_m")

_SECTIONS = ("scenario", "tubes", "slave", "controller", "sensor", "master", "environment")
_REQUIRED = ("scenario", "tubes", "slave", "master")
_PROPOSED_ONLY = ("n_model_nodes", "max_model_force", "bias_correction",
                  "max_consecutive_rod_failures", "rod_method")
_ROD_METHODS = ("exact", "one_pass")

#: A point whose ``None`` coordinates are taken from the slave's initial tip.
TipRelativePoint = tuple[float | None, float | None, float | None]


def _resolve(point: TipRelativePoint, tip: Array) -> Array:
    return np.array([tip[i] if x is None else x for i, x in enumerate(point)], dtype=np.float64)


def waypoint_trajectory(times: ArrayLike, positions: ArrayLike) -> Callable[[float], Array]:
    """Piecewise-linear trajectory through ``positions`` (m, shape (k, 3)) at ``times``
    (s, shape (k,), increasing); held constant before the first and after the last.

    Examples
    --------
    >>> traj = waypoint_trajectory([0.0, 1.0], [[0, 0, 0.04], [0, 0, 0.05]])
    >>> round(float(traj(0.5)[2]), 12), round(float(traj(2.0)[2]), 12)
    (0.045, 0.05)
    """
    t = np.asarray(times, dtype=np.float64)
    pts = np.asarray(positions, dtype=np.float64)
    if t.ndim != 1 or pts.shape != (t.size, 3) or t.size < 1 or np.any(np.diff(t) <= 0):
        raise ValueError("waypoints need increasing times (k,) and positions (k, 3)")

    def traj(time: float) -> Array:
        return np.array([np.interp(time, t, pts[:, i]) for i in range(3)])

    return traj


@dataclass(frozen=True)
class StepMasterSpec:
    """Ideal position-source master jumping from ``start`` to ``end`` (m) at ``t_step_s``
    (s). ``None`` coordinates are those of the slave's initial tip."""

    start: TipRelativePoint = (None, None, None)
    end: TipRelativePoint = (None, None, None)
    t_step_s: float = 0.0

    type: ClassVar[str] = "step"

    def build(self, tip: Array) -> Master:
        """The master for a run whose slave starts with its tip at ``tip`` (m)."""
        return PositionSourceMaster(
            step_trajectory(_resolve(self.start, tip), _resolve(self.end, tip), self.t_step_s))


@dataclass(frozen=True)
class WaypointMasterSpec:
    """Ideal position-source master moving linearly between waypoints (m) at
    ``times_s`` (s); ``None`` coordinates are those of the slave's initial tip."""

    times_s: tuple[float, ...]
    positions: tuple[TipRelativePoint, ...]

    type: ClassVar[str] = "waypoints"

    def build(self, tip: Array) -> Master:
        """The master for a run whose slave starts with its tip at ``tip`` (m)."""
        pts = np.array([_resolve(p, tip) for p in self.positions])
        return PositionSourceMaster(waypoint_trajectory(self.times_s, pts))


@dataclass(frozen=True)
class DynamicMasterSpec:
    """Point master ``m p̈ + c ṗ = fm + fh`` (eq. (2) per axis), ``fh(t) = direction ·
    f(t)`` with ``f`` a 1-DOF operator profile (N) and ``direction`` a unit vector.

    Attributes
    ----------
    mass : float
        kg.
    damping : float
        N·s/m.
    position : tuple
        Initial position, m (``None`` coordinates: the slave's initial tip).
    direction : tuple of float
        Unit vector of the operator force, base frame.
    operator : OperatorForce or None
        ``f(t)``, N; None = no operator force.
    """

    mass: float
    damping: float
    position: TipRelativePoint = (None, None, None)
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    operator: OperatorForce | None = None

    type: ClassVar[str] = "dynamic"

    def build(self, tip: Array) -> Master:
        """The master for a run whose slave starts with its tip at ``tip`` (m)."""
        d = np.asarray(self.direction, dtype=np.float64)
        op = self.operator
        fh = None if op is None else (lambda t: d * float(op(t)))
        return DynamicMaster(self.mass, self.damping, _resolve(self.position, tip), fh)


MasterSpec = StepMasterSpec | WaypointMasterSpec | DynamicMasterSpec


@dataclass(frozen=True)
class SensorSpec:
    """Settings of :class:`~flexteleop.ctr.BackboneShapeSensor` (noise in m and
    rad, the seed of its generator)."""

    n_stations: int = 21
    position_noise: float = 0.0
    rotation_noise: float = 0.0
    measure_rotations: bool = True
    seed: int = 0

    def build(self) -> BackboneShapeSensor:
        """A fresh sensor (its noise generator restarts from ``seed``)."""
        return BackboneShapeSensor(self.n_stations, position_noise=self.position_noise,
                                   rotation_noise=self.rotation_noise,
                                   measure_rotations=self.measure_rotations, seed=self.seed)


class CtrSetup(NamedTuple):
    """The parts of one run, freshly built from a :class:`CtrScenario`."""

    slave: CtrSlave
    sensor: BackboneShapeSensor
    master: Master
    controller: CtrController


@dataclass(frozen=True)
class CtrScenario:
    """A validated CTR teleoperation scenario (format: ``docs/scenarios.md``).

    Attributes
    ----------
    name, description : str
    pair : TubePair
        The tube pair (the plant's and the controller's model).
    joints : tuple of float
        Initial joints ``[θ1, θ2, l]``, rad, rad, m.
    actuation : MasslessJoints or JointDynamics
    joint_load : bool
    n_nodes : int
        Nodes of the plant's rod.
    buckling_factor : float
    rod_method : str
    controller : str
        ``proposed`` or ``conventional``.
    gains : CtrGains
    rate_hz : float
        Hz.
    controller_options : mapping
        Extra keyword arguments of the proposed controller.
    sensor : SensorSpec
    master : StepMasterSpec, WaypointMasterSpec or DynamicMasterSpec
    environment : Environment
    duration_s : float
        s.
    snapshot_times_s : tuple of float
        s; times at which the backbone is stored.
    settling_fraction : float
        Settling band as a fraction of the master step, dimensionless.
    source : str
        File it came from.
    """

    name: str
    description: str
    pair: TubePair
    joints: tuple[float, float, float]
    master: MasterSpec
    actuation: MasslessJoints | JointDynamics = field(default_factory=MasslessJoints)
    joint_load: bool = True
    n_nodes: int = 41
    buckling_factor: float = 1.0
    rod_method: RodMethod = "exact"
    controller: str = "proposed"
    gains: CtrGains = field(default_factory=CtrGains.paper_sec4e)
    rate_hz: float = 1000.0
    controller_options: Mapping[str, Any] = field(default_factory=dict)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    environment: Environment = field(default_factory=CtrFreeSpace)
    duration_s: float = 1.0
    snapshot_times_s: tuple[float, ...] = ()
    settling_fraction: float = 0.02
    source: str = "<string>"

    kind: ClassVar[str] = "ctr"

    def with_duration(self, duration_s: float) -> CtrScenario:
        """The same scenario run for ``duration_s`` seconds (later snapshots dropped)."""
        snaps = tuple(t for t in self.snapshot_times_s if t <= duration_s)
        return dataclasses.replace(self, duration_s=duration_s, snapshot_times_s=snaps)

    def make_controller(self) -> CtrController:
        """A fresh controller (it only knows the tube model, gains and rate)."""
        cls = resolve_ctr_controller(self.controller)
        controller: CtrController = cls(self.pair, self.gains, rate_hz=self.rate_hz,
                                        **self.controller_options)
        return controller

    def build(self) -> CtrSetup:
        """Fresh slave, sensor, master and controller for one run."""
        slave = CtrSlave(self.pair, np.asarray(self.joints), environment=self.environment,
                         actuation=self.actuation, n_nodes=self.n_nodes,
                         joint_load=self.joint_load, buckling_factor=self.buckling_factor,
                         rod_method=self.rod_method)
        master = self.master.build(slave.state().tip)
        return CtrSetup(slave, self.sensor.build(), master, self.make_controller())

    def run(self, progress: Progress | None = None) -> CtrSimulationResult:
        """Simulate with :func:`~flexteleop.ctr.simulate_ctr_teleop`.

        ``progress(fraction)`` is called during the run.
        """
        setup = self.build()
        return simulate_ctr_teleop(setup.slave, setup.sensor, setup.master, setup.controller,
                                   self.duration_s, snapshot_times_s=self.snapshot_times_s,
                                   progress=progress)

    def check(self) -> None:
        """Raise what :meth:`run` would refuse before it computes anything (the run's
        size), without building the rod (a campaign asks it of every case at load)."""
        check_run_size(self.duration_s, self.rate_hz)


# -- results ------------------------------------------------------------------------------
def ctr_result_columns(result: CtrSimulationResult) -> dict[str, Array]:
    """The run as unit-suffixed columns (:meth:`CtrSimulationResult.to_columns`)."""
    return result.to_columns()


@dataclass(frozen=True)
class CtrRunMetrics:
    """Numbers that summarise a CTR run.

    Attributes
    ----------
    step_m : float
        ``|p(t_end) − q(0)|``, the master's move relative to the initial tip, m.
    settling_band_m : float
        ``settling_fraction × step_m``, m.
    settling_time_s : float
        First time after which ``|p − q| <= band`` to the end (the tip has reached the
        master), s; ``inf`` if never.
    tip_settling_time_s : float
        First time after which ``|q − q(t_end)| <= band`` (the tip is at rest, e.g. in
        contact where it cannot reach the master), s; ``inf`` if never.
    final_tip_error_m, max_tip_error_m : float
        ``|p − q|`` at the end and its largest value, m.
    final_tip_force_N, max_tip_force_N : float
        ``|fe|`` at the end and its largest value, N.
    final_master_force_N : float
        ``|fs|`` at the end, N.
    """

    step_m: float
    settling_band_m: float
    settling_time_s: float
    tip_settling_time_s: float
    final_tip_error_m: float
    max_tip_error_m: float
    final_tip_force_N: float
    max_tip_force_N: float
    final_master_force_N: float


def ctr_run_metrics(result: CtrSimulationResult, settling_fraction: float = 0.02
                    ) -> CtrRunMetrics:
    """Settling times and final errors/forces of a run (see :class:`CtrRunMetrics`)."""
    step = float(np.linalg.norm(result.master_position_m[-1] - result.tip_position_m[0]))
    band = settling_fraction * step
    err = result.tip_error_m
    rest = np.linalg.norm(result.tip_position_m - result.tip_position_m[-1], axis=1)
    fe = np.linalg.norm(result.tip_force_N, axis=1)
    return CtrRunMetrics(
        step_m=step,
        settling_band_m=band,
        settling_time_s=settling_time(result.t_s, err, 0.0, band),
        tip_settling_time_s=settling_time(result.t_s, rest, 0.0, band),
        final_tip_error_m=float(err[-1]),
        max_tip_error_m=float(np.max(err)),
        final_tip_force_N=float(fe[-1]),
        max_tip_force_N=float(np.max(fe)),
        final_master_force_N=float(np.linalg.norm(result.master_force_N[-1])),
    )


# -- parsing ------------------------------------------------------------------------------
class _CtrReader(ScenarioReader):
    """The shared reader plus the CTR-specific value shapes."""

    def point(self, section: str, key: str, value: Any) -> TipRelativePoint:
        """``[x, y, z]`` (m), where ``"tip"`` (whole or per coordinate) stands for the
        slave's initial tip."""
        if value == "tip":
            return (None, None, None)
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(section, key, f'must be [x, y, z] in m or "tip", got {value!r}')
        xs = [None if v == "tip" else self.number(section, key, v) for v in value]
        return (xs[0], xs[1], xs[2])

    def typed(self, section: str, fields: dict[str, Any], choices: Sequence[str]) -> str:
        """Pop and check the ``type`` key of a typed table."""
        value = self.required(section, fields, "type", f"one of {', '.join(choices)}")
        del fields["type"]
        return self.string(section, "type", value, choices)


def _tubes(rd: _CtrReader, data: Mapping[str, Any]) -> TubePair:
    sec = rd.section("tubes", ("preset", "tube1", "tube2", "limits"))
    limits = None
    if "limits" in sec:
        limits = rd.build("tubes.limits", JointLimits, rd.table("tubes.limits", sec["limits"],
                                                                None), also_known=())
    if "preset" in sec:
        for key in ("tube1", "tube2"):
            if key in sec:
                raise rd.fail("tubes", key, "give either preset or tube1 and tube2, not both")
        rd.string("tubes", "preset", sec["preset"], TUBE_PRESETS)
        pair = TubePair.paper_sec4e()
        tubes = (pair.tube1, pair.tube2)
        limits = limits if limits is not None else pair.limits
    else:
        tubes_list = []
        for key in ("tube1", "tube2"):
            fields = rd.table(f"tubes.{key}", rd.required(
                "tubes", sec, key, "a table EI, GJ, precurvature, length, or preset"), None)
            tubes_list.append(rd.build(f"tubes.{key}", PairTube, fields, also_known=()))
        tubes = (tubes_list[0], tubes_list[1])
    limits = limits if limits is not None else JointLimits()
    try:
        return TubePair(tubes[0], tubes[1], limits)
    except ParameterError as exc:  # a limit that does not fit the tubes
        where = "tubes.limits" if exc.name in ("length_min", "length_max") else "tubes"
        raise rd.fail(where, exc.name, str(exc)) from None


def _slave(rd: _CtrReader, pair: TubePair) -> dict[str, Any]:
    sec = rd.section("slave", ("joints", "actuation", "inertia", "damping", "joint_load",
                               "n_nodes", "buckling_factor", "rod_method"))
    joints = rd.vector("slave", "joints", rd.required("slave", sec, "joints",
                                                      "[theta1 rad, theta2 rad, l m]"), 3)
    lo, hi = pair.limits.length_min, float(pair.limits.length_max or math.inf)
    if not lo <= joints[2] <= hi:
        raise rd.fail("slave", "joints", f"l = {joints[2]} m is outside the joint limits "
                      f"[{lo}, {hi}] m")
    act_name = rd.string("slave", "actuation", sec.get("actuation", "massless"),
                         ("massless", "dynamic"))
    dyn: dict[str, Any] = {k: sec[k] for k in ("inertia", "damping") if k in sec}
    actuation: MasslessJoints | JointDynamics
    if act_name == "massless":
        if dyn:
            raise rd.fail("slave", next(iter(dyn)), 'only for actuation = "dynamic"')
        actuation = MasslessJoints()
    else:
        actuation = rd.build("slave", JointDynamics, dyn)
    return {
        "joints": (joints[0], joints[1], joints[2]),
        "actuation": actuation,
        "joint_load": rd.boolean("slave", "joint_load", sec.get("joint_load", True)),
        "n_nodes": rd.integer("slave", "n_nodes", sec.get("n_nodes", 41), 3),
        "buckling_factor": rd.positive("slave", "buckling_factor",
                                       sec.get("buckling_factor", 1.0)),
        "rod_method": cast(RodMethod, rd.string("slave", "rod_method",
                                                sec.get("rod_method", "exact"), _ROD_METHODS)),
    }


def _controller(rd: _CtrReader, pair: TubePair) -> dict[str, Any]:
    gain_keys = ("kc1", "kc2", "kc3", "kc4")
    sec = rd.section("controller", ("name", "rate_hz", *gain_keys, *_PROPOSED_ONLY))
    name = rd.string("controller", "name", sec.get("name", "proposed"))
    try:
        cls = resolve_ctr_controller(name)
    except UnknownNameError as exc:
        raise rd.fail("controller", "name", str(exc)) from None
    rate = rd.positive("controller", "rate_hz", sec.get("rate_hz", 1000.0))
    conventional = issubclass(cls, ConventionalCtrController)
    defaults = CtrGains.conventional() if conventional else CtrGains.paper_sec4e()
    gains_kw: dict[str, Any] = dict(defaults.as_dict())
    gains_kw.update({k: rd.numbers("controller", k, sec[k]) for k in gain_keys if k in sec})
    gains = rd.construct("controller", CtrGains, **gains_kw)
    options: dict[str, Any] = {}
    for key in _PROPOSED_ONLY:
        if key not in sec:
            continue
        if not issubclass(cls, PositionExchangeCtrController):
            raise rd.fail("controller", key, 'only for name = "proposed" (or its subclasses)')
        value = sec[key]
        if key == "bias_correction":
            options[key] = rd.boolean("controller", key, value)
        elif key == "rod_method":
            options[key] = rd.string("controller", key, value, _ROD_METHODS)
        elif key == "max_model_force":
            options[key] = rd.positive("controller", key, value)
        else:
            options[key] = rd.integer("controller", key, value,
                                      3 if key == "n_model_nodes" else 1)
    out = {"controller": name, "gains": gains, "rate_hz": rate, "controller_options": options}
    # Build once so that every constructor check runs at load time.
    rd.construct("controller", CtrScenario.make_controller,
                 CtrScenario("check", "", pair, (0.0, 0.0, 0.0), StepMasterSpec(), **out))
    return out


def _sensor(rd: _CtrReader) -> SensorSpec:
    sec = rd.section("sensor", ("n_stations", "position_noise", "rotation_noise",
                                "measure_rotations", "seed"))
    spec = SensorSpec(
        n_stations=rd.integer("sensor", "n_stations", sec.get("n_stations", 21), MIN_STATIONS),
        position_noise=rd.nonnegative("sensor", "position_noise",
                                      sec.get("position_noise", 0.0)),
        rotation_noise=rd.nonnegative("sensor", "rotation_noise",
                                      sec.get("rotation_noise", 0.0)),
        measure_rotations=rd.boolean("sensor", "measure_rotations",
                                     sec.get("measure_rotations", True)),
        seed=rd.integer("sensor", "seed", sec.get("seed", 0), 0),
    )
    rd.construct("sensor", spec.build)
    return spec


def _master(rd: _CtrReader, data: Mapping[str, Any],
            base_dir: str | os.PathLike[str] | None) -> MasterSpec:
    fields = rd.table("master", data["master"], None)
    kind = rd.typed("master", fields, ("step", "waypoints", "dynamic"))
    allowed = {"step": ("start", "end", "t_step_s"), "waypoints": ("times_s", "positions"),
               "dynamic": ("mass", "damping", "position", "operator")}[kind]
    sec = rd.table("master", fields, allowed)
    if kind == "step":
        end = rd.point("master", "end", rd.required("master", sec, "end", "[x, y, z] in m"))
        return StepMasterSpec(rd.point("master", "start", sec.get("start", "tip")), end,
                              rd.nonnegative("master", "t_step_s", sec.get("t_step_s", 0.0)))
    if kind == "waypoints":
        times = rd.vector("master", "times_s", rd.required("master", sec, "times_s"))
        if not times:
            raise rd.fail("master", "times_s", "needs at least one time")
        raw = rd.required("master", sec, "positions", "a list of [x, y, z] in m")
        if not isinstance(raw, list) or len(raw) != len(times):
            raise rd.fail("master", "positions",
                          f"must be a list of {len(times)} points, one per entry of times_s")
        if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise rd.fail("master", "times_s", f"must be >= 0 and increasing, got {times}")
        return WaypointMasterSpec(times, tuple(rd.point("master", "positions", p) for p in raw))
    op = None
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    if "operator" in sec:
        op_fields = rd.table("master.operator", sec["operator"], None)
        if "direction" in op_fields:
            d = np.asarray(rd.vector("master.operator", "direction",
                                     op_fields.pop("direction"), 3))
            norm = float(np.linalg.norm(d))
            if norm == 0.0:
                raise rd.fail("master.operator", "direction", "must be a non-zero vector")
            direction = (float(d[0] / norm), float(d[1] / norm), float(d[2] / norm))
        op = read_operator(rd, "master.operator", op_fields, base_dir, ("type", "direction"))
    spec = DynamicMasterSpec(
        rd.positive("master", "mass", rd.required("master", sec, "mass", "kg")),
        rd.nonnegative("master", "damping", rd.required("master", sec, "damping", "N s/m")),
        rd.point("master", "position", sec.get("position", "tip")), direction, op)
    return spec


def _environment(rd: _CtrReader, data: Mapping[str, Any]) -> Environment:
    if "environment" not in data:
        return CtrFreeSpace()
    fields = rd.table("environment", data["environment"], None)
    kind = rd.typed("environment", fields, ("free", "plane", "sphere"))
    if kind == "free":
        return cast(CtrFreeSpace, rd.build("environment", CtrFreeSpace, fields))
    inclusion = fields.pop("inclusion", None)
    k = rd.positive("environment", "stiffness", fields.pop("stiffness", 50.0))
    stiffness: float | InclusionStiffness = k
    if inclusion is not None:
        inc = rd.table("environment.inclusion", inclusion, None)
        stiffness = rd.build("environment.inclusion", InclusionStiffness, inc, also_known=(),
                             k_soft=k)
    cls = PlaneTissue if kind == "plane" else SphereTissue
    return cast(Environment, rd.build("environment", cls, fields,
                                      ("type", "stiffness", "inclusion"), stiffness=stiffness))


def parse_ctr_scenario(data: Mapping[str, Any], source: str = "<string>",
                       base_dir: str | os.PathLike[str] | None = None) -> CtrScenario:
    """Validate a parsed CTR scenario mapping (``[scenario] kind = "ctr"``).

    The parameters are those of :func:`flexteleop.scenarios.parse_scenario`, the parser
    of every kind; ``base_dir`` is where a ``samples`` operator's ``csv`` resolves.

    Raises
    ------
    ScenarioError
        Naming the file, the section and the key: unknown sections or keys, missing
        sections or keys, wrong types or lengths, non-physical values.
    """
    rd = _CtrReader(source, data)
    rd.check_sections(_SECTIONS, _REQUIRED)
    if scenario_kind(data, source) != "ctr":
        raise rd.fail("scenario", "kind", 'must be "ctr" for a CTR scenario')
    header, extra = rd.header(("snapshot_times_s", "settling_fraction"))
    snaps = rd.vector("scenario", "snapshot_times_s", extra.get("snapshot_times_s", []))
    for ts in snaps:
        if not 0.0 <= ts <= header.duration_s:
            raise rd.fail("scenario", "snapshot_times_s",
                          f"{ts} s is outside [0, duration_s = {header.duration_s}] s")
    fraction = rd.positive("scenario", "settling_fraction", extra.get("settling_fraction", 0.02))
    if fraction >= 1.0:
        raise rd.fail("scenario", "settling_fraction", f"must be < 1, got {fraction}")
    pair = _tubes(rd, data)
    slave = _slave(rd, pair)
    return CtrScenario(
        name=header.name, description=header.description, pair=pair,
        master=_master(rd, data, base_dir),
        **slave, **_controller(rd, pair), sensor=_sensor(rd), environment=_environment(rd, data),
        duration_s=header.duration_s, snapshot_times_s=snaps, settling_fraction=fraction,
        source=source,
    )


SCENARIO_KINDS.add("ctr", parse_ctr_scenario)
