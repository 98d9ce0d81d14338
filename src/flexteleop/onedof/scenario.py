"""Scenario files (TOML), validated on load: 1-DOF runs and CTR teleoperation runs.

One loader, :func:`load_scenario`, reads both kinds; ``[scenario] kind`` says which
(``"1dof"``, the default when absent, or ``"ctr"``). Shipped files (package data in
``flexteleop/scenarios``, :func:`shipped_scenarios`) load by name: ``fig3``, ``fig4``,
``palpation`` (1-DOF), ``fig11``, ``ctr_press`` (CTR). Keys are SI; ``[scenario]``
keys carry their unit as a suffix, the others are the paper's symbols or the
parameter names of the class they configure. Full reference: ``docs/scenarios.md``.

1-DOF scenario (the shipped ``fig3.toml``; runs :func:`simulate_1dof`)::

    [scenario]
    kind = "1dof"                  # optional (default)
    name = "fig3"                  # required; output files are <name>.csv, ...
    description = "..."            # optional
    duration_s = 10.0              # required, s
    output_dt_s = 0.001            # optional, s

    [params]                       # optional: overrides of the paper's values (SI)
    kl = 200.0                     # any of m, c, m1, c1, m2, c2, kl, kc1..kc4

    [controller]                   # optional section; name: a registered controller
                                   # or your own class as "package.module:ClassName"
    name = "proposed"              # proposed | conventional
    rate_hz = 1000.0               # omit for the continuous-time controller
    delay_s = 0.0
    derivative = "exact"           # exact | filtered
    tau_d_s = 0.001

    [environment]                  # required
    type = "spring"                # spring | unilateral_spring | kelvin_voigt | free
    ke = 500.0                     # the fields of that environment class

    [operator]                     # required
    type = "sinusoid"              # sinusoid | step | ramp | constant | samples
    amplitude = 2.0
    frequency_hz = 0.5             # for samples: csv = "force.csv" (beside the TOML)

CTR scenario (:class:`~flexteleop.ctr.CtrScenario`; runs
:func:`~flexteleop.ctr.simulate_ctr_teleop`; defaults shown)::

    [scenario]
    kind = "ctr"                   # required for a CTR file
    name = "fig11"                 # required
    description = "..."
    duration_s = 1.5               # required, s
    snapshot_times_s = [0.0, 1.5]  # backbone snapshots, s (each in [0, duration_s])
    settling_fraction = 0.02       # settling band / master step (1)

    [tubes]                        # required: a preset ...
    preset = "paper_sec4e"         # TubePair.paper_sec4e()
    # ... or explicit tubes (tube1 inner, joint θ1; tube2 outer, θ2):
    # [tubes.tube1]  EI = 1.5e-4 (N m²), GJ = 1.5e-4 (N m²), precurvature = 15.0 (1/m),
    #                length = 0.1 (m);  [tubes.tube2] likewise
    # [tubes.limits] length_min = 0.0, length_max = 0.1 (m),
    #                theta1 = [-3.14159, 3.14159], theta2 = [...] (rad); optional

    [slave]                        # required
    joints = [1.0472, -1.0472, 0.0427]  # initial [θ1 rad, θ2 rad, l m], required
    actuation = "massless"         # massless | dynamic
    # inertia = [1e-5, 1e-5, 0.05]  # dynamic only: kg m², kg m², kg
    # damping = [1e-4, 1e-4, 1.0]   # dynamic only: N m s/rad, N m s/rad, N s/m
    joint_load = true              # tip force loads the joints, τ = Jᵀ fe
    n_nodes = 41                   # plant rod nodes
    buckling_factor = 1.0
    rod_method = "exact"           # exact | one_pass

    [controller]                   # optional
    name = "proposed"              # proposed | conventional
    rate_hz = 1000.0
    kc1 = [8.0, 8.0, 80.0]         # diagonals (or one number for all three); missing
    kc2 = [1e-3, 1e-3, 1e-3]       # ones take CtrGains.paper_sec4e() (proposed) or
    kc3 = [1e3, 1e3, 1e6]          # CtrGains.conventional() (conventional)
    kc4 = [5.0, 5.0, 5e3]
    # proposed only: n_model_nodes = 41, max_model_force (N), bias_correction = true,
    #                max_consecutive_rod_failures = 5, rod_method = "exact"

    [sensor]                       # optional
    n_stations = 21                # >= 4
    position_noise = 0.0           # m (std of each coordinate)
    rotation_noise = 0.0           # rad
    measure_rotations = true
    seed = 0

    [master]                       # required; points are [x, y, z] in m, where "tip"
    type = "step"                  # (whole or per coordinate) = the initial tip
    start = "tip"
    end = ["tip", "tip", 0.050]    # required
    t_step_s = 0.0
    # type = "waypoints": times_s = [0.0, 0.2], positions = ["tip", [..]] (linear)
    # type = "dynamic": mass (kg), damping (N s/m), position = "tip", and optionally
    #   [master.operator] direction = [0, 0, 1] and a 1-DOF operator profile
    #   (type = "ramp", slope = ..., ...): fh(t) = direction · f(t)

    [environment]                  # optional (default free)
    type = "plane"                 # free | plane | sphere
    point = [0.0, 0.0, 0.044]      # plane: a surface point, m; sphere: center, radius
    normal = [0.0, 0.0, -1.0]      # outward (towards the robot)
    stiffness = 20.0               # N/m
    # [environment.inclusion] k_hard (N/m), center (m), radius (m), edge (m): a hard
    #   inclusion in the tissue (stiffness becomes its k_soft)

Every problem raises :class:`ScenarioError` naming the file, the section and the key:
unknown sections or keys, missing sections or keys, wrong types or lengths,
non-physical values (e.g. ``x.toml: [environment] stiffness: must be > 0, got -20.0``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from flexteleop.core.progress import Progress
from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof.controllers.base import DERIVATIVES
from flexteleop.onedof.environment import ENVIRONMENTS, Environment1DOF
from flexteleop.onedof.params import PAPER_PARAMETER_NAMES, TeleoperatorParams
from flexteleop.onedof.simulate import SimulationResult, check_simulation_1dof, simulate_1dof
from flexteleop.onedof.spec import LoopSpec
from flexteleop.operators import OperatorForce
from flexteleop.scenarios import SCENARIO_KINDS
from flexteleop.scenarios._reader import ScenarioReader, read_operator, scenario_kind

__all__ = [
    "Scenario",
    "parse_1dof_scenario",
]

_SECTIONS = ("scenario", "params", "controller", "environment", "operator")
_REQUIRED = ("scenario", "environment", "operator")


@dataclass(frozen=True)
class Scenario:
    """A validated 1-DOF scenario (see the module docstring for the file format).

    Attributes
    ----------
    name, description : str
    params : TeleoperatorParams
    environment : Environment1DOF
    operator : OperatorForce
    controller : str
    rate_hz : float or None
        Hz; None = continuous-time controller.
    delay_s, tau_d_s, duration_s : float
        s.
    derivative : str
    output_dt_s : float or None
        s.
    source : str
        File it came from.
    """

    name: str
    description: str
    params: TeleoperatorParams
    environment: Environment1DOF
    operator: OperatorForce
    controller: str = "proposed"
    rate_hz: float | None = None
    delay_s: float = 0.0
    derivative: str = "exact"
    tau_d_s: float = 1e-3
    duration_s: float = 10.0
    output_dt_s: float | None = None
    source: str = "<string>"

    kind: ClassVar[str] = "1dof"
    #: Settling band of :meth:`SimulationResult.settling_time_s` in a campaign, as a
    #: fraction of the final master position (dimensionless).
    settling_fraction: ClassVar[float] = 0.02

    def with_duration(self, duration_s: float) -> Scenario:
        """The same scenario run for ``duration_s`` seconds."""
        return dataclasses.replace(self, duration_s=duration_s)

    @property
    def spec(self) -> LoopSpec:
        """The loop specification this scenario runs (parameters, controller, timing, tissue)."""
        return LoopSpec.from_options(
            self.params, controller=self.controller, rate_hz=self.rate_hz,
            delay_s=self.delay_s, derivative=self.derivative, tau_d_s=self.tau_d_s,
            environment=self.environment)

    def run(self, progress: Progress | None = None) -> SimulationResult:
        """Simulate this scenario with :func:`simulate_1dof`."""
        return simulate_1dof(self.spec, self.operator, duration_s=self.duration_s,
                             output_dt_s=self.output_dt_s, progress=progress)

    def check(self) -> None:
        """Raise what :meth:`run` would refuse before it computes anything (the rate, the
        output step, the run's size), without running
        (:func:`~flexteleop.onedof.simulate.check_simulation_1dof`)."""
        check_simulation_1dof(self.spec, self.operator, duration_s=self.duration_s,
                              output_dt_s=self.output_dt_s)

    # What a campaign's 1-DOF metrics ask of the scenario (the linear analyses).
    def _linear_environment(self) -> tuple[float, float] | None:
        """(ke N/m, be N s/m) of a linear (bilateral) environment, else None."""
        law = self.environment.contact_law()
        if law.unilateral:
            return None
        return float(law.ke), float(law.be)

    def stable_poles(self) -> bool | None:
        """The closed-loop poles are stable
        (:func:`~flexteleop.onedof.analysis.stability.closed_loop_poles`); None for a
        unilateral environment (no linear loop)."""
        from flexteleop.onedof.analysis.stability import closed_loop_poles

        env = self._linear_environment()
        if env is None:
            return None
        return bool(closed_loop_poles(self.spec, ke=env[0], be=env[1]).stable)

    def stiffness_contrast_1(self) -> float | None:
        """Felt-stiffness contrast of an inclusion twice as stiff as the environment,
        ``kt(2 ke) / kt(ke) − 1``, dimensionless, from the closed-form steady state
        (:func:`~flexteleop.onedof.analysis.steady_state.analytic_steady_state`); None
        for a unilateral environment, ``ke <= 0`` or a controller without one."""
        from flexteleop.onedof.analysis.steady_state import analytic_steady_state

        env = self._linear_environment()
        if env is None or env[0] <= 0 or self.controller not in ("proposed", "conventional"):
            return None
        kb = analytic_steady_state(self.params, env[0], self.controller).kt_N_per_m
        ki = analytic_steady_state(self.params, 2.0 * env[0], self.controller).kt_N_per_m
        return float(ki / kb - 1.0)


def parse_1dof_scenario(data: Mapping[str, Any], source: str = "<string>",
                        base_dir: str | os.PathLike[str] | None = None) -> Scenario:
    """Validate a parsed 1-DOF TOML mapping and build a :class:`Scenario`.

    ``base_dir`` resolves a relative ``csv`` path of a ``samples`` operator.
    """
    rd = ScenarioReader(source, data)
    rd.check_sections(_SECTIONS, _REQUIRED)
    kind = scenario_kind(data, source)
    if kind != "1dof":
        raise rd.fail("scenario", "kind", f"expected a 1dof scenario, got {kind!r}")
    header, sc = rd.header(("output_dt_s",))
    output_dt = None
    if "output_dt_s" in sc:
        output_dt = rd.positive("scenario", "output_dt_s", sc["output_dt_s"])

    names = tuple(n for n in PAPER_PARAMETER_NAMES if n != "ke")
    pr = rd.section("params", names + ("ke",))
    if "ke" in pr:
        raise rd.fail("params", "ke", "belongs to the [environment] section")
    overrides = {k: rd.number("params", k, v) for k, v in pr.items()}
    params = rd.construct("params", TeleoperatorParams.paper().with_overrides, overrides)

    ct = rd.section("controller", ("name", "rate_hz", "delay_s", "derivative", "tau_d_s"))
    # A registered name or a user's class as "package.module:ClassName".
    controller = rd.string("controller", "name", ct.get("name", "proposed"))
    rate = rd.positive("controller", "rate_hz", ct["rate_hz"]) if "rate_hz" in ct else None
    delay = rd.nonnegative("controller", "delay_s", ct.get("delay_s", 0.0))
    derivative = (rd.string("controller", "derivative", ct["derivative"], DERIVATIVES)
                  if "derivative" in ct else None)
    tau_d = rd.positive("controller", "tau_d_s", ct["tau_d_s"]) if "tau_d_s" in ct else None
    # Validated once, as the loop specification the run will use (options that do not
    # apply, unknown controllers and fractional delays are reported under [controller]).
    rd.construct("controller", _controller_spec, params, controller, rate, delay, derivative,
                 tau_d)

    env_fields = rd.table("environment", data["environment"], None)
    env_type = rd.string("environment", "type", rd.required(
        "environment", env_fields, "type", f"one of {', '.join(ENVIRONMENTS)}"),
        tuple(ENVIRONMENTS))
    del env_fields["type"]
    environment = rd.build("environment", ENVIRONMENTS[env_type], env_fields)

    op_fields = rd.table("operator", data["operator"], None)
    operator = read_operator(rd, "operator", op_fields, base_dir)

    return Scenario(header.name, header.description, params, environment, operator,
                    controller, rate, delay, derivative or "exact",
                    1e-3 if tau_d is None else tau_d, header.duration_s, output_dt, source)


def _controller_spec(params: TeleoperatorParams, controller: str, rate: float | None,
                     delay: float, derivative: str | None, tau_d: float | None) -> LoopSpec:
    if rate is None and delay > 0.0:  # a scenario is simulated: delays are in samples
        raise ParameterError("delay_s", "a delay needs a digital controller (rate_hz)")
    try:
        return LoopSpec.from_options(params, controller=controller, rate_hz=rate,
                                     delay_s=delay, derivative=derivative, tau_d_s=tau_d)
    except UnknownNameError as exc:  # report under [controller] name
        raise ParameterError("name", str(exc)) from None


SCENARIO_KINDS.add("1dof", parse_1dof_scenario)
