"""The ``"ctr5"`` scenario kind: a 5-DOF CTR teleoperation run described in TOML.

``flexteleop run ctr5`` runs the shipped ``scenarios/ctr5.toml``. Sections:

* ``[scenario]`` kind = "ctr5", name, description, duration_s, settling_fraction;
* ``[robot]`` name (a shipped robot, e.g. "fig5") or file; ``joints`` (J values);
* ``[controller]`` name (a name of :data:`CTR5_CONTROLLERS`, "proposed" or
  "conventional", or a user's class as ``package.module:ClassName``, built as
  ``cls(robot, gains, rate_hz=...)``), rate_hz, kc1 (3), kc2 (3), kc3 (J), kc4 (J);
* ``[sensor]`` n_stations, position_noise, encoder_noise, seed;
* ``[master]`` type = "step_circle": step (3, m), radius_m, frequency_hz, tilt_rad,
  t_circle_s, periods;
* ``[environment]`` type = "free" or "plane" (point, normal, stiffness).
"""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from flexteleop.core.progress import Progress
from flexteleop.core.registry import Registry
from flexteleop.ctr5.master import step_circle_trajectory
from flexteleop.ctr5.simulate import (
    Ctr5SimulationResult,
    check_ctr5_run_size,
    simulate_ctr5_teleop,
)
from flexteleop.errors import FlexTeleopError, SimulationDivergedError, UnknownNameError
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.scenarios import SCENARIO_KINDS
from flexteleop.scenarios._reader import ScenarioReader, scenario_kind
from flexteleop.spatial.controllers import Ctr5Conventional, Ctr5Gains, Ctr5PositionExchange
from flexteleop.spatial.environment import CtrFreeSpace, PlaneTissue
from flexteleop.spatial.interfaces import Array, Environment
from flexteleop.spatial.master import PositionSourceMaster
from flexteleop.spatial.metrics import settling_time

__all__ = ["CTR5_CONTROLLERS", "Ctr5Scenario", "ctr5_metrics", "parse_ctr5_scenario"]

#: ctr5 controller name -> class, built as ``cls(robot, gains, rate_hz=...)``. A scenario may
#: also name a user's class as ``package.module:ClassName``.
CTR5_CONTROLLERS: Registry[type] = Registry("ctr5 controller")
CTR5_CONTROLLERS.add("proposed", Ctr5PositionExchange)
CTR5_CONTROLLERS.add("conventional", Ctr5Conventional)


def _default_gains(cls: type, robot: TubeRobot) -> Ctr5Gains:
    """A class's own ``default_gains(robot)`` if it has one, the rival's for a
    :class:`Ctr5Conventional`, else :class:`Ctr5Gains` ()."""
    own = getattr(cls, "default_gains", None)
    if callable(own):
        return Ctr5Gains(**own(robot).as_dict())
    if issubclass(cls, Ctr5Conventional):
        return Ctr5Gains.conventional(robot.n_joints, robot.n_tubes)
    return Ctr5Gains()


@dataclass(frozen=True)
class Ctr5Scenario:
    """A parsed ctr5 scenario (see the module docstring); :meth:`run` simulates it."""

    name: str
    description: str
    source: str
    robot_name: str
    joints: tuple[float, ...]
    controller: str
    rate_hz: float
    gains: dict[str, tuple[float, ...]]
    sensor: dict[str, Any]
    master: dict[str, Any]
    environment: dict[str, Any]
    duration_s: float
    settling_fraction: float
    kind: str = "ctr5"

    def with_duration(self, duration_s: float) -> Ctr5Scenario:
        """The same scenario with another duration (s)."""
        return replace(self, duration_s=float(duration_s))

    def build(self) -> tuple[Any, Any, Any, Any]:
        """(slave, sensor, master, controller)."""
        from flexteleop.ctr5.plant import Ctr5Slave
        from flexteleop.spatial.sensor import TubeShapeSensor

        robot = TubeRobot.from_toml(self.robot_name)
        env: Environment
        e = self.environment
        if e["type"] == "plane":
            env = PlaneTissue(e["point"], e["normal"], e["stiffness"])
        else:
            env = CtrFreeSpace()
        slave = Ctr5Slave(robot, self.joints, environment=env)
        sensor = TubeShapeSensor(**self.sensor)
        q0 = slave.backbone().positions[-1].copy()
        m = self.master
        traj = step_circle_trajectory(q0, m["step"], radius_m=m["radius_m"],
                                      frequency_hz=m["frequency_hz"], tilt_rad=m["tilt_rad"],
                                      t_circle_s=m["t_circle_s"], periods=m["periods"])
        master = PositionSourceMaster(traj)
        g = self.gains
        cls = CTR5_CONTROLLERS.resolve_class(self.controller)
        base = _default_gains(cls, robot)
        gains = Ctr5Gains(g.get("kc1", base.kc1), g.get("kc2", base.kc2),
                          g.get("kc3", base.kc3), g.get("kc4", base.kc4))
        ctrl = cls(robot, gains, rate_hz=self.rate_hz)
        return slave, sensor, master, ctrl

    def run(self, progress: Progress | None = None) -> Ctr5SimulationResult:
        """Simulate the scenario; ``progress(fraction)`` during the run."""
        slave, sensor, master, ctrl = self.build()
        return simulate_ctr5_teleop(slave, sensor, master, ctrl, self.duration_s,
                                    progress=progress)

    def compute_outputs(self) -> tuple[dict[str, Array], dict[str, Any], bytes, str]:
        """(columns, summary, png bytes, message) for ``flexteleop run``; writes nothing.

        Raises
        ------
        SimulationDivergedError
            The run-health monitor stopped the run (diverging or oscillating), naming the
            verdict, the tick and the time.
        """
        from flexteleop.plotting.ctr5 import plot_ctr5_tracking

        t0 = time.perf_counter()
        res = self.run()
        wall = time.perf_counter() - t0
        if res.status != "ok":  # the same contract as the tube pair's ``flexteleop run``
            raise SimulationDivergedError(f"{self.name}: {res.health.describe()}",
                                          float(res.t_s[-1]))
        summary: dict[str, Any] = {
            "scenario": self.name, "kind": "ctr5", "description": self.description,
            "source": self.source, "robot": self.robot_name, "controller": self.controller,
            "rate_hz": self.rate_hz, "duration_s": float(res.t_s[-1]),
            "n_ticks": int(res.t_s.size), "wall_time_s": wall, "message": res.message,
            "counters": res.counters, "initial_joints": list(self.joints),
            **ctr5_metrics(res, self.master["t_circle_s"], self.settling_fraction),
        }
        fig = plot_ctr5_tracking(res, title=f"{self.name}: {self.description}")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        return res.to_columns(), summary, buf.getvalue(), f"{res.message}; {wall:.3g} s"

    def check(self) -> None:
        """Raise what :meth:`run` would refuse before it computes anything (the run's
        size), without building the robot (a campaign asks it of every case at load)."""
        check_ctr5_run_size(self.duration_s, self.rate_hz, len(self.joints))


def ctr5_metrics(res: Ctr5SimulationResult, t_circle_s: float,
                 settling_fraction: float = 0.02) -> dict[str, Any]:
    """Tracking numbers of a step-then-circle run.

    ``settling_time_s``: first time after which ``|p − q|`` stays within
    ``settling_fraction`` of the step size until the circle starts (None if never);
    ``rms_tracking_error_m`` / ``max_tracking_error_m`` over the circle phase
    ``t >= t_circle_s``; ``final_tip_error_m`` at the last tick; ``step_error_m`` at
    the last tick before the circle; ``status`` the run-health verdict
    (``"ok"``, ``"diverging"`` or ``"oscillating"``: :attr:`Ctr5SimulationResult.status`;
    a run that is not ``ok`` stopped early and its other numbers cover only what ran).
    """
    e = res.tip_error_m
    t = res.t_s
    step = float(np.linalg.norm(res.master_position_m[0] - res.tip_position_m[0]))
    band = max(settling_fraction * step, 1e-12)
    pre = t < t_circle_s - 1e-12
    ts = settling_time(t[pre], e[pre], 0.0, band) if pre.sum() > 1 else math.inf
    circ = ~pre
    return {
        "status": res.status,
        "step_m": step,
        "settling_band_m": band,
        "settling_time_s": float(ts) if math.isfinite(ts) else None,
        "step_error_m": float(e[pre][-1]) if pre.any() else None,
        "rms_tracking_error_m": float(np.sqrt(np.mean(e[circ] ** 2))) if circ.any() else None,
        "max_tracking_error_m": float(np.max(e[circ])) if circ.any() else None,
        "final_tip_error_m": float(e[-1]),
        "saturated_ticks": int(res.saturated.sum()),
        "unstable_limited_ticks": int(res.unstable_limited.sum()),
    }


_SECTIONS = ("scenario", "robot", "controller", "sensor", "master", "environment")


def parse_ctr5_scenario(data: Mapping[str, Any], source: str = "<string>",
                        base_dir: str | os.PathLike[str] | None = None) -> Ctr5Scenario:
    """Validate a parsed ``kind = "ctr5"`` mapping.

    Raises
    ------
    ScenarioError
        Naming the file, section and key.
    """
    rd = ScenarioReader(source, data)
    rd.check_sections(_SECTIONS, ("scenario", "robot", "master"))
    if scenario_kind(data, source) != "ctr5":
        raise rd.fail("scenario", "kind", 'must be "ctr5"')
    header, extra = rd.header(("settling_fraction",))
    frac = rd.positive("scenario", "settling_fraction", extra.get("settling_fraction", 0.02))
    rob = rd.section("robot", ("name", "joints"))
    rname = rd.string("robot", "name", rd.required("robot", rob, "name"))
    if base_dir is not None and rname.endswith(".toml") and not os.path.isabs(rname):
        rname = os.path.join(os.fspath(base_dir), rname)
    try:
        robot = TubeRobot.from_toml(rname)
    except FlexTeleopError as exc:
        raise rd.fail("robot", "name", str(exc)) from None
    joints = rd.vector("robot", "joints", rd.required("robot", rob, "joints"), robot.n_joints)
    from flexteleop.mechanics.tubes.model import project_joints

    _, moved = project_joints(robot, np.asarray(joints, dtype=np.float64))
    if moved:
        raise rd.fail("robot", "joints", f"{list(joints)} is outside the joint limits")
    ctl = rd.section("controller", ("name", "rate_hz", "kc1", "kc2", "kc3", "kc4"))
    cname = rd.string("controller", "name", ctl.get("name", "proposed"))
    try:
        CTR5_CONTROLLERS.resolve_class(cname)
    except UnknownNameError as exc:
        raise rd.fail("controller", "name", str(exc)) from None
    rate = rd.positive("controller", "rate_hz", ctl.get("rate_hz", 1000.0))
    gains: dict[str, tuple[float, ...]] = {}
    for key, n in (("kc1", 3), ("kc2", 3), ("kc3", robot.n_joints), ("kc4", robot.n_joints)):
        if key in ctl:
            v = rd.vector("controller", key, ctl[key], n)
            if any(x < 0 or (x == 0 and key != "kc2") for x in v):
                raise rd.fail("controller", key, "must be > 0 (kc2 >= 0)")
            gains[key] = tuple(float(x) for x in v)
    sen = rd.section("sensor", ("n_stations", "position_noise", "encoder_noise", "seed"))
    sensor = {"n_stations": rd.integer("sensor", "n_stations", sen.get("n_stations", 11), 2),
              "position_noise": rd.nonnegative("sensor", "position_noise",
                                                sen.get("position_noise", 0.0)),
              "encoder_noise": rd.nonnegative("sensor", "encoder_noise",
                                               sen.get("encoder_noise", 0.0)),
              "seed": rd.integer("sensor", "seed", sen.get("seed", 0), 0)}
    ms = rd.section("master", ("type", "step", "radius_m", "frequency_hz", "tilt_rad",
                               "t_circle_s", "periods"))
    rd.string("master", "type", ms.get("type", "step_circle"), ("step_circle",))
    master = {"step": rd.vector("master", "step", rd.required("master", ms, "step"), 3),
              "radius_m": rd.nonnegative("master", "radius_m", ms.get("radius_m", 0.0)),
              "frequency_hz": rd.positive("master", "frequency_hz", ms.get("frequency_hz", 0.5)),
              "tilt_rad": rd.number("master", "tilt_rad", ms.get("tilt_rad", 0.0)),
              "t_circle_s": rd.nonnegative("master", "t_circle_s", ms.get("t_circle_s", 0.0)),
              "periods": rd.nonnegative("master", "periods", ms.get("periods", 1.0))}
    env = rd.section("environment", ("type", "point", "normal", "stiffness"))
    etype = rd.string("environment", "type", env.get("type", "free"), ("free", "plane"))
    environment: dict[str, Any] = {"type": etype}
    if etype == "plane":
        environment["point"] = rd.vector("environment", "point",
                                         rd.required("environment", env, "point"), 3)
        environment["normal"] = rd.vector("environment", "normal",
                                          rd.required("environment", env, "normal"), 3)
        environment["stiffness"] = rd.positive("environment", "stiffness",
                                               env.get("stiffness", 50.0))
        try:  # a zero normal is refused here, naming the file and key, not at run time
            PlaneTissue(environment["point"], environment["normal"], environment["stiffness"])
        except FlexTeleopError as exc:
            raise rd.fail("environment", "normal", str(exc)) from None
    return Ctr5Scenario(header.name, header.description, source, rname,
                        tuple(float(x) for x in joints), cname, rate, gains, sensor, master,
                        environment, header.duration_s, frac)


SCENARIO_KINDS.add("ctr5", parse_ctr5_scenario)
