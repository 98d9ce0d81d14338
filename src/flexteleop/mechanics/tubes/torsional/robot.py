"""Tube and robot descriptions of the N-tube torsional model, and the robot TOML format.

See ``docs/tubes.md`` for the format, the conventions and the equations.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray

from ...._validation import as_vector, check_finite, check_nonnegative, check_positive
from ....errors import ParameterError, ScenarioError, UnknownNameError
from ....robots import robot_file_text, shipped_robots
from ....scenarios import ScenarioReader, did_you_mean

if TYPE_CHECKING:
    from .solver import TubeLoopSolver, TubeSolution

__all__ = ["ROBOT_KEYS", "PackedTubes", "PrecurvedSection", "Tube", "TubeRobot", "read_robot_file",
           "shipped_robots"]

#: Default largest integration step, m: a tip error of about 1e-9 m on the shipped
#: robots (fig5 loaded: 1.1e-9 m; docs/tubes.md, "Convergence").
DEFAULT_MAX_STEP_M = 2.0e-3

#: Density of superelastic NiTi, kg/m³ (used only when gravity is requested).
NITI_DENSITY_KG_M3 = 6450.0


@dataclass(frozen=True)
class PrecurvedSection:
    """One section of constant precurvature.

    Parameters
    ----------
    length_m : float
        Section length, m (> 0).
    precurvature_per_m : array_like, shape (2,), 1/m
        ``(ux, uy)`` in the tube's own material frame; ``(0, κ)`` bends the tube
        towards its ``+x`` axis (as in ``flexteleop.mechanics.tubes.pair``).
    """

    length_m: float
    precurvature_per_m: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "length_m", check_positive("length_m", self.length_m))
        u = as_vector("precurvature_per_m", self.precurvature_per_m, 2)
        object.__setattr__(self, "precurvature_per_m", (float(u[0]), float(u[1])))


@dataclass(frozen=True)
class Tube:
    """One tube: cross-section, material and precurvature.

    Parameters
    ----------
    outer_radius_m, inner_radius_m : float
        Radii, m; ``0 <= inner < outer``.
    length_m : float
        Total length L_i from the actuator to the distal end, m (> 0).
    youngs_modulus_Pa : float
        E, Pa (> 0).
    poisson_ratio : float, optional
        ν in (-1, 0.5); gives ``G = E / (2 (1 + ν))``. Default 0.3 unless
        ``shear_modulus_Pa`` is given.
    shear_modulus_Pa : float, optional
        G, Pa; overrides ``poisson_ratio``.
    sections : sequence of PrecurvedSection
        Precurved sections from proximal to distal; the last one ends at the distal end;
        the remaining proximal part is straight. Empty: a straight tube.
    density_kg_m3 : float
        ρ, kg/m³ (only used with gravity).

    Notes
    -----
    ``EI = E π (ro⁴ − ri⁴)/4``, ``GJ = G π (ro⁴ − ri⁴)/2`` (Rucker et al. 2010, Sec. II;
    Dupont et al. 2010, eq. 3).
    """

    outer_radius_m: float
    inner_radius_m: float
    length_m: float
    youngs_modulus_Pa: float
    poisson_ratio: float | None = None
    shear_modulus_Pa: float | None = None
    sections: tuple[PrecurvedSection, ...] = ()
    density_kg_m3: float = NITI_DENSITY_KG_M3

    def __post_init__(self) -> None:
        ro = check_positive("outer_radius_m", self.outer_radius_m)
        ri = check_finite("inner_radius_m", self.inner_radius_m)
        if not 0.0 <= ri < ro:
            raise ParameterError("inner_radius_m", f"must satisfy 0 <= inner < outer = {ro}, "
                                 f"got {ri}")
        object.__setattr__(self, "outer_radius_m", ro)
        object.__setattr__(self, "inner_radius_m", ri)
        object.__setattr__(self, "length_m", check_positive("length_m", self.length_m))
        object.__setattr__(self, "youngs_modulus_Pa",
                           check_positive("youngs_modulus_Pa", self.youngs_modulus_Pa))
        if self.shear_modulus_Pa is not None:
            object.__setattr__(self, "shear_modulus_Pa",
                               check_positive("shear_modulus_Pa", self.shear_modulus_Pa))
        nu = 0.3 if self.poisson_ratio is None else check_finite("poisson_ratio",
                                                                  self.poisson_ratio)
        if not -1.0 < nu < 0.5:
            raise ParameterError("poisson_ratio", f"must lie in (-1, 0.5), got {nu}")
        object.__setattr__(self, "poisson_ratio", nu)
        secs = tuple(self.sections)
        for s in secs:
            if not isinstance(s, PrecurvedSection):
                raise ParameterError("sections", "must be PrecurvedSection instances")
        total = sum(s.length_m for s in secs)
        if total > self.length_m * (1.0 + 1e-12):
            raise ParameterError("sections", f"total precurved length {total} m exceeds "
                                 f"length_m = {self.length_m} m")
        object.__setattr__(self, "sections", secs)
        object.__setattr__(self, "density_kg_m3",
                           check_positive("density_kg_m3", self.density_kg_m3))

    @classmethod
    def with_precurved_tip(cls, *, outer_radius_m: float, inner_radius_m: float,
                           length_m: float, youngs_modulus_Pa: float,
                           precurved_length_m: float,
                           precurvature_per_m: ArrayLike,
                           poisson_ratio: float | None = None,
                           shear_modulus_Pa: float | None = None,
                           density_kg_m3: float = NITI_DENSITY_KG_M3) -> Tube:
        """A tube with one distal precurved section (the TOML's short form).

        Parameters are those of :class:`Tube`, plus ``precurved_length_m`` (m) and
        ``precurvature_per_m`` ((2,), 1/m, tube frame). A zero precurved length gives a
        straight tube.
        """
        pl = check_finite("precurved_length_m", precurved_length_m)
        if pl < 0.0:
            raise ParameterError("precurved_length_m", f"must be >= 0, got {pl}")
        u = as_vector("precurvature_per_m", precurvature_per_m, 2)
        secs = (PrecurvedSection(pl, (float(u[0]), float(u[1]))),) if pl > 0.0 else ()
        return cls(outer_radius_m=outer_radius_m, inner_radius_m=inner_radius_m,
                   length_m=length_m, youngs_modulus_Pa=youngs_modulus_Pa,
                   poisson_ratio=poisson_ratio, shear_modulus_Pa=shear_modulus_Pa,
                   sections=secs, density_kg_m3=density_kg_m3)

    @property
    def second_moment_m4(self) -> float:
        """I = π (ro⁴ − ri⁴) / 4, m⁴."""
        return math.pi * (self.outer_radius_m**4 - self.inner_radius_m**4) / 4.0

    @property
    def shear_modulus(self) -> float:
        """G, Pa (given, or ``E / (2 (1 + ν))``)."""
        if self.shear_modulus_Pa is not None:
            return float(self.shear_modulus_Pa)
        return self.youngs_modulus_Pa / (2.0 * (1.0 + float(self.poisson_ratio or 0.0)))

    @property
    def bending_stiffness(self) -> float:
        """EI, N·m²."""
        return self.youngs_modulus_Pa * self.second_moment_m4

    @property
    def torsional_stiffness(self) -> float:
        """GJ with J = 2I, N·m²."""
        return self.shear_modulus * 2.0 * self.second_moment_m4

    @property
    def linear_density(self) -> float:
        """ρ A, kg/m."""
        return self.density_kg_m3 * math.pi * (self.outer_radius_m**2 - self.inner_radius_m**2)

    def section_table(self) -> tuple[FloatArray, FloatArray,
                                     FloatArray]:
        """Tube-local (from the actuator) starts, ends (m) and precurvatures (k, 2)."""
        k = len(self.sections)
        a = np.empty(k)
        b = np.empty(k)
        u = np.empty((k, 2))
        end = self.length_m
        for j in range(k - 1, -1, -1):
            sec = self.sections[j]
            b[j] = end
            a[j] = end - sec.length_m
            u[j] = sec.precurvature_per_m
            end = a[j]
        a = np.maximum(a, 0.0)
        return a, b, u


@short_repr
@dataclass(frozen=True, eq=False)
class PackedTubes:
    """The per-tube constants of a :class:`TubeRobot`, packed for the solver's kernels.

    Built once by the robot (``TubeRobot.packed``); do not modify the arrays. Tubes are
    innermost first; section tables are padded to the largest section count ``S``
    (``S >= 1``) and only the first ``n_sections[i]`` entries of row i are used.

    Attributes
    ----------
    bending_stiffness_Nm2 : ndarray, shape (N,), N·m²
        EI_i.
    torsional_stiffness_Nm2 : ndarray, shape (N,), N·m²
        GJ_i.
    length_m : ndarray, shape (N,), m
        L_i.
    section_start_m, section_end_m : ndarray, shape (N, S), m
        Tube-local (from the actuator) start and end of each precurved section.
    section_precurvature_per_m : ndarray, shape (N, S, 2), 1/m
        (ux, uy) of each section in the tube's material frame.
    n_sections : ndarray, shape (N,), int64
        Number of precurved sections of each tube.
    linear_density_kg_per_m : ndarray, shape (N,), kg/m
        ρ_i A_i (used with gravity).
    max_breaks : int
        Upper bound on the grid's break points (tube ends, section boundaries, s = 0).
    """

    bending_stiffness_Nm2: FloatArray
    torsional_stiffness_Nm2: FloatArray
    length_m: FloatArray
    section_start_m: FloatArray
    section_end_m: FloatArray
    section_precurvature_per_m: FloatArray
    n_sections: NDArray[np.int64]
    linear_density_kg_per_m: FloatArray
    max_breaks: int

    @classmethod
    def of(cls, tubes: tuple[Tube, ...]) -> PackedTubes:
        """Pack ``tubes`` (innermost first)."""
        n = len(tubes)
        smax = max(1, max(len(t.sections) for t in tubes))
        a = np.zeros((n, smax))
        b = np.zeros((n, smax))
        u = np.zeros((n, smax, 2))
        ns = np.zeros(n, dtype=np.int64)
        for i, t in enumerate(tubes):
            ai, bi, ui = t.section_table()
            k = len(ai)
            ns[i] = k
            a[i, :k] = ai
            b[i, :k] = bi
            u[i, :k] = ui
        # left writeable: numba compiles a separate specialisation for read-only arrays,
        # and every caller of the kernels would pay for it
        return cls(
            bending_stiffness_Nm2=np.array([t.bending_stiffness for t in tubes]),
            torsional_stiffness_Nm2=np.array([t.torsional_stiffness for t in tubes]),
            length_m=np.array([t.length_m for t in tubes]),
            section_start_m=a, section_end_m=b, section_precurvature_per_m=u, n_sections=ns,
            linear_density_kg_per_m=np.array([t.linear_density for t in tubes]),
            max_breaks=2 + n + 2 * int(ns.sum()) + 2)


def read_robot_file(path: str | os.PathLike[str]) -> tuple[str, str]:
    """The ``(source, text)`` of a robot file, or of a shipped robot given by name.

    ``source`` is the path, or ``<name>.toml`` for a shipped robot (for messages and
    provenance).

    Raises
    ------
    UnknownNameError
        Not a file and not a shipped robot.
    ScenarioError
        The file cannot be read.
    """
    p = Path(path)
    if p.suffix != ".toml" and not p.exists():
        name = str(path)
        if name not in shipped_robots():
            raise UnknownNameError("robot", name, shipped_robots())
        return f"{name}.toml", robot_file_text(name)
    try:
        return str(p), p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read robot file ({exc.strerror})") from None


@dataclass(frozen=True, eq=False)
class TubeRobot:
    """A concentric tube robot: tubes innermost first, translation groups, grid.

    Parameters
    ----------
    tubes : sequence of Tube
        Innermost first; N >= 1.
    translation_groups : sequence of sequence of int, optional
        0-based tube indices that share one translation carriage (equal β). Default:
        each tube translates on its own. The robot's joints are the N rotations followed
        by one translation per group (``n_joints = N + len(groups)``).
    max_step_m : float
        Largest RK4 step, m (the grid also has a node at every discontinuity).
    name : str
        Free text.

    Notes
    -----
    Joint conventions (``docs/tubes.md``): tube i occupies s ∈ [β_i, β_i + L_i],
    s = 0 is the constraint point where the tubes leave the actuation unit, β_i <= 0;
    α_i is the rotation of tube i's actuator about the base z axis (right-handed), so
    the tube's angle at s = 0 is ``θ_i(0) = α_i − β_i u_iz(0)`` (transmission twist).
    """

    tubes: tuple[Tube, ...]
    translation_groups: tuple[tuple[int, ...], ...] = ()
    max_step_m: float = DEFAULT_MAX_STEP_M
    name: str = ""
    #: The tubes' constants packed for the solver (derived; init=False, so that
    #: dataclasses.replace() packs the new robot's tubes afresh).
    packed: PackedTubes = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tubes = tuple(self.tubes)
        if len(tubes) < 1:
            raise ParameterError("tubes", "need at least one tube")
        for t in tubes:
            if not isinstance(t, Tube):
                raise ParameterError("tubes", f"must be Tube instances, got {type(t).__name__}")
        for i in range(1, len(tubes)):
            if tubes[i].inner_radius_m < tubes[i - 1].outer_radius_m * (1.0 - 1e-12):
                raise ParameterError(
                    f"tubes[{i}].inner_radius_m",
                    f"{tubes[i].inner_radius_m} m is smaller than the outer radius "
                    f"{tubes[i - 1].outer_radius_m} m of tubes[{i - 1}] (innermost first)")
        object.__setattr__(self, "tubes", tubes)
        n = len(tubes)
        if not self.translation_groups:
            groups: tuple[tuple[int, ...], ...] = tuple((i,) for i in range(n))
        else:
            groups = tuple(tuple(int(i) for i in g) for g in self.translation_groups)
            flat = sorted(i for g in groups for i in g)
            if flat != list(range(n)) or any(len(g) == 0 for g in groups):
                raise ParameterError("translation_groups",
                                     f"must partition the tube indices 0..{n - 1}, got {groups}")
        object.__setattr__(self, "translation_groups", groups)
        object.__setattr__(self, "max_step_m", check_positive("max_step_m", self.max_step_m))
        object.__setattr__(self, "packed", PackedTubes.of(tubes))

    # ---- construction -------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> TubeRobot:
        """Read a robot file (or a shipped robot by name, e.g. ``"fig5"``).

        Parameters
        ----------
        path : str or path-like
            A ``.toml`` file, or the name of a shipped robot (:func:`shipped_robots`).

        Returns
        -------
        TubeRobot

        Raises
        ------
        UnknownNameError
            Neither a file nor a shipped robot.
        ScenarioError
            Unreadable file, bad TOML, an unknown key or table (with the nearest valid
            name), or a missing/ill-typed/non-physical key (the message names the file,
            the table and the key, e.g. ``tube[2].outer_radius_m``).
        """
        source, text = read_robot_file(path)
        return cls.from_toml_text(text, source=source)

    @classmethod
    def from_toml_text(cls, text: str, source: str = "<string>") -> TubeRobot:
        """Parse a robot description from TOML text (see :meth:`from_toml`)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
        return cls.from_mapping(data, source)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<mapping>") -> TubeRobot:
        """Build from the parsed TOML mapping (see :meth:`from_toml`).

        Every key is checked: an unknown key or table (a typo such as
        ``[[tube.sectoin]]`` or ``poison_ratio``) is a :class:`ScenarioError` naming the
        file, the table and the key, with the nearest valid name (:data:`ROBOT_KEYS`).
        """
        rd = _RobotReader(source, data)
        unknown = sorted(set(data) - set(ROBOT_KEYS[""]))
        if unknown:
            raise rd.fail("", unknown[0], "unknown top-level key (known: "
                          f"{', '.join(ROBOT_KEYS[''])}){did_you_mean(unknown[0], ROBOT_KEYS[''])}")
        tubes_raw = data.get("tube")
        if not isinstance(tubes_raw, list) or not tubes_raw:
            raise ScenarioError(f"{source}: tube: need at least one [[tube]] table")
        tubes = [_tube_from_mapping(rd, t, f"tube[{i}]") for i, t in enumerate(tubes_raw, start=1)]
        groups = _groups_from_toml(rd, data.get("translation_groups"), len(tubes))
        solver = rd.table("solver", _as_dict(data.get("solver", {})), ROBOT_KEYS["solver"])
        step = rd.number("solver", "max_step_m", solver.get("max_step_m", DEFAULT_MAX_STEP_M))
        name = rd.string("", "name", data.get("name", ""))
        for i in range(1, len(tubes)):
            if tubes[i].inner_radius_m < tubes[i - 1].outer_radius_m * (1.0 - 1e-12):
                raise ScenarioError(
                    f"{source}: tube[{i + 1}].inner_radius_m: {tubes[i].inner_radius_m} m is "
                    f"smaller than tube[{i}].outer_radius_m = {tubes[i - 1].outer_radius_m} m "
                    "(tubes are listed innermost first)")
        robot: TubeRobot = rd.construct("", cls, tuple(tubes), groups, step, name)
        return robot

    # ---- basic properties -----------------------------------------------------------
    @property
    def n_tubes(self) -> int:
        """N, the number of tubes."""
        return len(self.tubes)

    @property
    def n_joints(self) -> int:
        """J = N rotations + one translation per group."""
        return self.n_tubes + len(self.translation_groups)

    @property
    def joint_names(self) -> list[str]:
        """Names of the J joints: ``alpha_1..alpha_N`` then ``beta_g1..`` per group."""
        names = [f"alpha_{i + 1}" for i in range(self.n_tubes)]
        for g in self.translation_groups:
            names.append("beta_" + "_".join(str(i + 1) for i in g))
        return names

    def tube_translations(self, group_translations_m: ArrayLike) -> FloatArray:
        """Per-tube β (N,), m, from one translation per group (len(groups),), m."""
        g = as_vector("group_translations_m", group_translations_m,
                      len(self.translation_groups))
        out = np.empty(self.n_tubes)
        for k, grp in enumerate(self.translation_groups):
            out[list(grp)] = g[k]
        return out

    def joint_jacobian_matrix(self) -> FloatArray:
        """Map (2N, J) from robot joint rates to per-tube ``(α̇, β̇)``."""
        n = self.n_tubes
        T = np.zeros((2 * n, self.n_joints))
        T[:n, :n] = np.eye(n)
        for k, grp in enumerate(self.translation_groups):
            for i in grp:
                T[n + i, n + k] = 1.0
        return T

    def check_joints(self, rotations_rad: ArrayLike, translations_m: ArrayLike,
                     *, tol: float = 1e-12) -> tuple[FloatArray, FloatArray]:
        """Validate per-tube joints against the limits; return them as float arrays.

        Parameters
        ----------
        rotations_rad : array_like, shape (N,), rad
            α_i, actuator rotations about the base z axis.
        translations_m : array_like, shape (N,), m
            β_i, actuator positions (tube i occupies [β_i, β_i + L_i]).
        tol : float
            Slack on the limits, m.

        Returns
        -------
        alpha, beta : ndarray, shape (N,)

        Raises
        ------
        ParameterError
            Wrong shape, non-finite, or outside the limits: ``β_i <= 0``,
            ``β_i + L_i > 0`` (innermost) / ``>= 0``, ``β_inner <= β_outer``,
            ``β_inner + L_inner >= β_outer + L_outer``, and equal β inside a
            translation group.
        """
        n = self.n_tubes
        tol = check_nonnegative("tol", tol)  # NaN would pass every limit
        a = as_vector("rotations_rad", rotations_rad, n)
        b = as_vector("translations_m", translations_m, n)
        L = self.packed.length_m
        for i in range(n):
            if b[i] > tol:
                raise ParameterError("translations_m",
                                     f"beta_{i + 1} = {b[i]} m must be <= 0 (the actuator "
                                     "cannot pass the constraint point)")
            if b[i] + L[i] < -tol:
                raise ParameterError("translations_m",
                                     f"beta_{i + 1} = {b[i]} m retracts tube {i + 1} behind "
                                     f"the base (needs beta >= -L = {-L[i]} m)")
        if b[0] + L[0] <= tol:
            raise ParameterError("translations_m", "the innermost tube must extend past s = 0")
        for i in range(1, n):
            if b[i - 1] > b[i] + tol:
                raise ParameterError("translations_m",
                                     f"beta_{i} = {b[i - 1]} m > beta_{i + 1} = {b[i]} m: an "
                                     "inner tube must start no later than the outer one")
            if b[i - 1] + L[i - 1] < b[i] + L[i] - tol:
                raise ParameterError("translations_m",
                                     f"tube {i} ends at {b[i - 1] + L[i - 1]} m, before tube "
                                     f"{i + 1} at {b[i] + L[i]} m: an inner tube must end no "
                                     "earlier than the outer one")
        for grp in self.translation_groups:
            if len(grp) > 1 and np.ptp(b[list(grp)]) > tol:
                raise ParameterError("translations_m",
                                     f"tubes {[i + 1 for i in grp]} translate together and "
                                     f"need equal beta, got {b[list(grp)].tolist()}")
        return a, b

    def translation_range(self) -> list[tuple[float, float]]:
        """Per-tube box bounds on β, m (the ordering constraints come on top)."""
        return [(-t.length_m, 0.0) for t in self.tubes]

    # ---- solving ----------------------------------------------------------------------
    def solve(self, rotations_rad: ArrayLike, translations_m: ArrayLike,
              tip_force_N: ArrayLike | None = None, tip_moment_Nm: ArrayLike | None = None,
              *, distributed_force_N_per_m: ArrayLike | None = None,
              gravity_m_s2: ArrayLike | None = None, tol: float = 1e-12,
              raise_on_failure: bool = True) -> TubeSolution:
        """Static equilibrium under load (same as :func:`~.solver.solve_tubes`).

        Parameters
        ----------
        rotations_rad : array_like, shape (N,), rad
            Actuator rotations α_i about the base z axis, innermost first.
        translations_m : array_like, shape (N,), m
            Actuator positions β_i <= 0 (tube i occupies [β_i, β_i + L_i]).
        tip_force_N, tip_moment_Nm : array_like, shape (3,), optional
            Dead force (N) and moment (N·m) on the innermost tube's tip, base frame.
        distributed_force_N_per_m : array_like, shape (3,), optional
            Uniform dead load along the exposed backbone, N/m, base frame.
        gravity_m_s2 : array_like, shape (3,), optional
            Gravity, m/s², base frame.
        tol : float
            Boundary residual tolerance, rad.
        raise_on_failure : bool
            Raise on non-convergence (default) or return ``converged=False``.

        Returns
        -------
        TubeSolution
            Backbone, tube twists, internal loads, tip pose, ``stable``; ``jacobian``
            (6, 2N) and ``compliance`` (6, 6) computed on first access.

        Raises
        ------
        ParameterError
            Bad input or joints outside the limits (the message names the joint).
        ConvergenceError
            No equilibrium found.
        """
        from .solver import solve_tubes

        return solve_tubes(self, rotations_rad, translations_m, tip_force_N, tip_moment_Nm,
                           distributed_force_N_per_m=distributed_force_N_per_m,
                           gravity_m_s2=gravity_m_s2, tol=tol,
                           raise_on_failure=raise_on_failure)

    def solver(self, *, tol: float = 1e-12, max_iter: int = 30) -> TubeLoopSolver:
        """A preallocated, warm-started solver for a control loop.

        Parameters
        ----------
        tol : float
            Boundary residual tolerance, rad.
        max_iter : int
            Newton iterations per call.

        Returns
        -------
        TubeLoopSolver
            ``solve(rotations_rad (N,), translations_m (N,), tip_force_N (3,))`` returns the
            tip position (3,) in m, warm-started from the previous call.
        """
        from .solver import TubeLoopSolver

        return TubeLoopSolver(self, tol=tol, max_iter=max_iter)


#: The keys of a robot file, by table ("" is the top level; docs/tubes.md).
ROBOT_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "translation_groups", "solver", "tube"),
    "solver": ("max_step_m",),
    "tube": ("outer_radius_m", "inner_radius_m", "length_m", "youngs_modulus_Pa",
             "poisson_ratio", "shear_modulus_Pa", "density_kg_m3", "precurved_length_m",
             "precurvature_per_m", "section"),
    "tube.section": ("length_m", "precurvature_per_m"),
}

_TUBE_REQUIRED = ("outer_radius_m", "inner_radius_m", "length_m", "youngs_modulus_Pa")


class _RobotReader(ScenarioReader):
    """The scenario files' checked reader, with the robot files' dotted key paths
    (``x.toml: tube[2].length_m: ...``)."""

    def fail(self, section: str, key: str | None, msg: str) -> ScenarioError:
        where = ".".join(part for part in (section, key) if part)
        return ScenarioError(f"{self.source}: {where}: {msg}")


def _as_dict(v: object) -> object:
    # the reader's tables are dicts; a Mapping given to from_mapping is accepted too
    return dict(v) if isinstance(v, Mapping) else v


def _groups_from_toml(rd: _RobotReader, raw: object, n: int) -> tuple[tuple[int, ...], ...]:
    """``translation_groups`` (1-based tube numbers in the file) as 0-based tuples."""
    if raw is None:
        return ()
    ok = isinstance(raw, list) and all(
        isinstance(g, list) and all(isinstance(i, int) and not isinstance(i, bool) for i in g)
        for g in raw)
    if not ok:
        raise rd.fail("", "translation_groups", "must be a list of lists of 1-based tube "
                      "numbers, e.g. [[1], [2, 3]]")
    lists = cast(list[list[int]], raw)  # checked above
    flat = sorted(i for g in lists for i in g)
    if flat != list(range(1, n + 1)) or any(not g for g in lists):
        raise rd.fail("", "translation_groups", f"must partition the tube numbers 1..{n} "
                      f"(1-based), got {lists}")
    return tuple(tuple(i - 1 for i in g) for g in lists)


def _tube_from_mapping(rd: _RobotReader, raw: object, key: str) -> Tube:
    t = rd.table(key, _as_dict(raw), ROBOT_KEYS["tube"])
    vals = {k: rd.number(key, k, rd.required(key, t, k)) for k in _TUBE_REQUIRED}
    nu = rd.number(key, "poisson_ratio", t["poisson_ratio"]) if "poisson_ratio" in t else None
    g = (rd.number(key, "shear_modulus_Pa", t["shear_modulus_Pa"])
         if "shear_modulus_Pa" in t else None)
    rho = rd.number(key, "density_kg_m3", t.get("density_kg_m3", NITI_DENSITY_KG_M3))
    short = [k for k in ("precurved_length_m", "precurvature_per_m") if k in t]
    secs: list[PrecurvedSection] = []
    if "section" in t:
        if short:
            raise rd.fail(key, None, f"give either [[{key}.section]] tables or "
                          "precurved_length_m/precurvature_per_m, not both")
        if not isinstance(t["section"], list):
            raise rd.fail(key, "section", "must be an array of tables ([[tube.section]])")
        for j, raw_sec in enumerate(t["section"], start=1):
            sk = f"{key}.section[{j}]"
            sec = rd.table(sk, _as_dict(raw_sec), ROBOT_KEYS["tube.section"])
            length = rd.number(sk, "length_m", rd.required(sk, sec, "length_m"))
            u = rd.vector(sk, "precurvature_per_m",
                          rd.required(sk, sec, "precurvature_per_m"), 2)
            secs.append(rd.construct(sk, PrecurvedSection, length, (u[0], u[1])))
    elif short:
        if len(short) != 2:
            raise rd.fail(key, None, "precurved_length_m and precurvature_per_m go together")
        pl = rd.nonnegative(key, "precurved_length_m", t["precurved_length_m"])
        u = rd.vector(key, "precurvature_per_m", t["precurvature_per_m"], 2)
        if pl > 0:
            secs.append(PrecurvedSection(pl, (u[0], u[1])))
    tube: Tube = rd.construct(
        key, Tube, outer_radius_m=vals["outer_radius_m"], inner_radius_m=vals["inner_radius_m"],
        length_m=vals["length_m"], youngs_modulus_Pa=vals["youngs_modulus_Pa"],
        poisson_ratio=nu, shear_modulus_Pa=g, sections=tuple(secs), density_kg_m3=rho)
    return tube
