"""Shape sensing of a tube robot's backbone (e.g. a multi-core FBG fibre) with the
joint encoders, and the reading checks the controllers run first.

:class:`StationShapeSensor` samples the slave's backbone at ``n_stations`` stations spread
uniformly over the current arc length, adds seeded Gaussian noise to positions (a random
rotation vector to each frame, and to the encoders) and stamps the reading with the
slave's time. How the stations are read off the model's nodes is the sensor's
``interpolation``: ``"spline"`` (the nodes themselves when the stations fall on them,
else a cubic spline through the positions and Slerp of the frames: the tube-pair
default, :class:`BackboneShapeSensor`) or ``"linear"`` (linear interpolation of the
positions and the frame of the first node at or beyond each station, up to one node
spacing distal: the N-tube default, :class:`TubeShapeSensor`). Both defaults are kept
so that the shipped scenarios reproduce their published numbers.

:func:`validate_reading` (the tube-pair controllers: >= 4 stations and a chord test, no
inextensible backbone has neighbouring stations whose chord differs from their
arc-length spacing by more than :data:`MAX_CHORD_DEVIATION`) and
:func:`validate_reading5` (the N-tube controllers: >= 2 stations, J encoders) raise
:class:`~flexteleop.errors.SensorError` naming the field and the time stamp.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from flexteleop._validation import check_count, check_nonnegative, check_seed
from flexteleop.errors import ParameterError, SensorError
from flexteleop.spatial.interfaces import Array, ShapeReading, Slave

__all__ = ["MAX_CHORD_DEVIATION", "MIN_STATIONS_5", "MIN_STATIONS_PAIR", "BackboneShapeSensor",
           "StationShapeSensor", "TubeShapeSensor", "reading_ok", "validate_reading",
           "validate_reading5"]

#: Fewest stations a tube-pair controller accepts (a curvature estimate needs a few points).
MIN_STATIONS_PAIR = 4
#: Fewest stations an N-tube controller accepts.
MIN_STATIONS_5 = 2
#: Largest accepted relative difference ``|chord / Δs − 1|`` between the distance of two
#: neighbouring stations and their arc-length spacing. An inextensible backbone has
#: ``chord / Δs = sinc(κΔs/2) ∈ (0.5, 1]`` for any curvature ``κ < 3.79 / Δs`` (3.79 rad
#: of bending between stations, far beyond a CTR), so a larger deviation is measurement
#: error.
MAX_CHORD_DEVIATION = 0.5

Interpolation = Literal["spline", "linear"]


class StationShapeSensor:
    """Backbone positions (and frames) at stations + joint encoders, with noise.

    Parameters
    ----------
    n_stations : int
        Stations from base to tip (>= 2; the tube-pair controllers need >= 4).
    interpolation : {"spline", "linear"}, optional
        How stations between model nodes are read (module docstring); default
        :attr:`default_interpolation`.
    position_noise : float
        Standard deviation of each position coordinate, m.
    rotation_noise : float
        Standard deviation of each component of a random rotation vector per frame, rad.
    encoder_noise : float
        Standard deviation of each joint encoder, rad for the rotations; the
        translations (the joints after ``slave.robot.n_tubes``; none for a slave without
        ``robot``) get ``encoder_noise / 100`` m (1 cm ~ 1 rad, as the IK weighting).
    measure_rotations : bool
        Report frames (True) or positions only.
    seed : int or numpy.random.Generator
        Noise seed.

    Examples
    --------
    >>> StationShapeSensor(11, position_noise=1e-5).n_stations
    11
    """

    #: Interpolation when none is given.
    default_interpolation: ClassVar[Interpolation] = "spline"

    def __init__(self, n_stations: int = 21, *, interpolation: Interpolation | None = None,
                 position_noise: float = 0.0, rotation_noise: float = 0.0,
                 encoder_noise: float = 0.0, measure_rotations: bool = True,
                 seed: int | np.random.Generator = 0) -> None:
        self.n_stations = check_count("n_stations", n_stations, 2)
        if interpolation is None:
            interpolation = self.default_interpolation
        if interpolation not in ("spline", "linear"):
            raise ParameterError("interpolation", f'must be "spline" or "linear", got '
                                 f"{interpolation!r}")
        self.interpolation = interpolation
        self.position_noise = check_nonnegative("position_noise", position_noise)
        self.rotation_noise = check_nonnegative("rotation_noise", rotation_noise)
        self.encoder_noise = check_nonnegative("encoder_noise", encoder_noise)
        self.measure_rotations = bool(measure_rotations)
        self._rng = (seed if isinstance(seed, np.random.Generator)
                     else np.random.default_rng(check_seed("seed", seed)))

    def _stations(self, s_nodes: Array, positions: Array, rotations: Array
                  ) -> tuple[Array, Array, Array | None]:
        """Station arc lengths (m,), positions (m, 3) and frames (or None if not measured)."""
        stations = np.linspace(s_nodes[0], s_nodes[-1], self.n_stations)
        want_rot = self.measure_rotations
        if self.interpolation == "linear":
            pos = np.empty((self.n_stations, 3))
            for k in range(3):
                pos[:, k] = np.interp(stations, s_nodes, positions[:, k])
            rot = None
            if want_rot:
                idx = np.clip(np.searchsorted(s_nodes, stations), 0, s_nodes.size - 1)
                rot = np.array(rotations[idx], dtype=np.float64)
            return stations, pos, rot
        n = s_nodes.shape[0]
        if (n - 1) % (self.n_stations - 1) == 0:
            idx = np.arange(0, n, (n - 1) // (self.n_stations - 1))
            return (stations, np.array(positions[idx], dtype=np.float64),
                    np.array(rotations[idx], dtype=np.float64) if want_rot else None)
        pos = CubicSpline(s_nodes, positions, axis=0)(stations)
        rot = (Slerp(s_nodes, Rotation.from_matrix(rotations))(stations).as_matrix()
               if want_rot else None)
        return stations, pos, rot

    def read(self, slave: Slave) -> ShapeReading:
        """One reading of ``slave``: positions (m, 3) m, frames (m, 3, 3), joints (J,)."""
        bb = slave.backbone()
        stations, pos, rot = self._stations(np.asarray(bb.s, dtype=np.float64),
                                            bb.positions, bb.rotations)
        joints = np.array(slave.joint_positions(), dtype=np.float64)
        rng = self._rng
        if self.position_noise > 0.0:
            pos = pos + rng.normal(0.0, self.position_noise, pos.shape)
        if self.encoder_noise > 0.0:
            nt = joints.size
            scale = np.ones(nt)
            # translations are the trailing joints: noise / 100 m
            n_rot = int(getattr(getattr(slave, "robot", None), "n_tubes", nt))
            scale[n_rot:] = 0.01
            joints += rng.normal(0.0, self.encoder_noise, nt) * scale
        if rot is not None and self.rotation_noise > 0.0:
            w = rng.normal(0.0, self.rotation_noise, (self.n_stations, 3))
            rot = rot @ Rotation.from_rotvec(w).as_matrix()
        return ShapeReading(t=float(slave.time), s=stations, positions=pos, rotations=rot,
                            joints=joints)


class BackboneShapeSensor(StationShapeSensor):
    """:class:`StationShapeSensor` reading the stations by ``"spline"`` unless told otherwise."""

    default_interpolation: ClassVar[Interpolation] = "spline"


class TubeShapeSensor(StationShapeSensor):
    """:class:`StationShapeSensor` reading the stations by ``"linear"`` unless told otherwise."""

    default_interpolation: ClassVar[Interpolation] = "linear"


@njit(cache=True)
def _finite_increasing(s, pos, rot, joints, tol):  # pragma: no cover - compiled
    """True if every value is finite, ``s`` strictly increases and every chord is within
    ``tol`` of its arc-length spacing (shapes checked by the caller)."""
    for i in range(s.shape[0]):
        if not (abs(s[i]) < math.inf) or (i > 0 and not (s[i] > s[i - 1])):
            return False
        for k in range(3):
            if not (abs(pos[i, k]) < math.inf):
                return False
        if i > 0:
            c = math.sqrt((pos[i, 0] - pos[i - 1, 0]) ** 2 + (pos[i, 1] - pos[i - 1, 1]) ** 2
                          + (pos[i, 2] - pos[i - 1, 2]) ** 2)
            if not (abs(c / (s[i] - s[i - 1]) - 1.0) <= tol):
                return False
    for i in range(rot.shape[0]):
        for r in range(3):
            for c in range(3):
                if not (abs(rot[i, r, c]) < math.inf):
                    return False
    for k in range(3):
        if not (abs(joints[k]) < math.inf):
            return False
    return True


_NO_ROTATIONS = np.empty((0, 3, 3))
_F64 = np.dtype(np.float64)


def validate_reading(reading: ShapeReading, *, min_stations: int = MIN_STATIONS_PAIR) -> None:
    """Check a sensor reading before a controller uses it.

    A well-formed float64 reading is checked by one compiled pass (about 1 µs); anything
    else goes through the detailed checks, which name the problem.

    Raises
    ------
    SensorError
        Wrong shapes, too few stations, non-increasing arc length, non-finite values,
        or neighbouring stations whose distance differs from their arc-length spacing by
        more than :data:`MAX_CHORD_DEVIATION` (relative); the message names the field and
        the time stamp.
    """
    pos, s, rot, joints = reading.positions, reading.s, reading.rotations, reading.joints
    nd = np.ndarray
    if (
        type(pos) is nd and type(s) is nd and type(joints) is nd
        and pos.dtype == _F64 and s.dtype == _F64 and joints.dtype == _F64
        and pos.ndim == 2 and pos.shape[1] == 3 and s.shape == (pos.shape[0],)
        and pos.shape[0] >= min_stations and joints.shape == (3,)
        and (rot is None or (type(rot) is nd and rot.dtype == _F64
                             and rot.shape == (pos.shape[0], 3, 3)))
        and _finite_increasing(s, pos, _NO_ROTATIONS if rot is None else rot, joints,
                               MAX_CHORD_DEVIATION)
    ):
        return
    _validate_reading_detailed(reading, min_stations)


def _validate_reading_detailed(reading: ShapeReading, min_stations: int) -> None:
    t = reading.t
    s = np.asarray(reading.s)
    pos = np.asarray(reading.positions)
    if pos.ndim != 2 or pos.shape[1] != 3 or s.ndim != 1 or s.shape[0] != pos.shape[0]:
        raise SensorError(
            f"shape reading at t = {t:.6g} s: positions must be (m, 3) with m stations "
            f"matching s, got positions {pos.shape} and s {s.shape}"
        )
    if pos.shape[0] < min_stations:
        raise SensorError(
            f"shape reading at t = {t:.6g} s has {pos.shape[0]} stations; "
            f"at least {min_stations} are needed to estimate the curvature"
        )
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(s))):
        raise SensorError(f"shape reading at t = {t:.6g} s contains NaN or inf positions")
    if np.any(np.diff(s) <= 0.0):
        raise SensorError(f"shape reading at t = {t:.6g} s: station arc lengths must increase")
    ratio = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(s)
    dev = np.abs(ratio - 1.0)
    if np.any(dev > MAX_CHORD_DEVIATION):
        i = int(np.argmax(dev))
        raise SensorError(
            f"shape reading at t = {t:.6g} s: stations {i} and {i + 1} are "
            f"{ratio[i] * (s[i + 1] - s[i]):.3g} m apart but {s[i + 1] - s[i]:.3g} m apart "
            f"along the backbone (chord / arc = {ratio[i]:.3g}; an inextensible backbone "
            f"gives {1 - MAX_CHORD_DEVIATION:g} to 1): the station positions are mostly "
            "measurement error"
        )
    if reading.rotations is not None:
        rot = np.asarray(reading.rotations)
        if rot.shape != (pos.shape[0], 3, 3) or not np.all(np.isfinite(rot)):
            raise SensorError(
                f"shape reading at t = {t:.6g} s: rotations must be finite with shape "
                f"({pos.shape[0]}, 3, 3), got {rot.shape}"
            )
    joints = np.asarray(reading.joints)
    if joints.shape != (3,) or not np.all(np.isfinite(joints)):
        raise SensorError(f"joint encoder reading at t = {t:.6g} s is not 3 finite values")


@njit(cache=True)
def reading_ok(pos, s, joints, n_joints, min_stations):  # pragma: no cover - compiled
    """True when a shape reading passes :func:`validate_reading5`
    (shapes, station count, finite values, increasing ``s``) — the fast path; the checks
    with messages run only when this is False."""
    m = pos.shape[0]
    if pos.shape[1] != 3 or s.shape[0] != m or m < min_stations:
        return False
    if joints.shape[0] != n_joints:
        return False
    for i in range(m):
        if not (math.isfinite(s[i]) and math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1])
                and math.isfinite(pos[i, 2])):
            return False
        if i > 0 and not s[i] > s[i - 1]:
            return False
    for k in range(n_joints):
        if not math.isfinite(joints[k]):
            return False
    return True


def validate_reading5(reading: ShapeReading, n_joints: int) -> None:
    """Check a reading before a ctr5 controller uses it.

    Raises
    ------
    SensorError
        Wrong shapes, fewer than :data:`MIN_STATIONS_5` stations, non-increasing arc
        length, non-finite values, or not ``n_joints`` encoder values; names the field
        and the time stamp.
    """
    pos = reading.positions
    s = reading.s
    j = reading.joints
    f64 = _F64
    # fast path (compiled, ~1 µs): float64 arrays of the right rank that pass every check
    if (type(pos) is np.ndarray and type(s) is np.ndarray and type(j) is np.ndarray
            and pos.dtype == f64 and s.dtype == f64 and j.dtype == f64
            and pos.ndim == 2 and s.ndim == 1 and j.ndim == 1
            and reading_ok(pos, s, j, n_joints, MIN_STATIONS_5)):
        return
    t = reading.t
    pos = np.asarray(pos)
    s = np.asarray(s)
    if pos.ndim != 2 or pos.shape[1] != 3 or s.shape != (pos.shape[0],):
        raise SensorError(f"shape reading at t = {t:.6g} s: positions must be (m, 3) matching "
                          f"s, got {pos.shape} and {s.shape}")
    if pos.shape[0] < MIN_STATIONS_5:
        raise SensorError(f"shape reading at t = {t:.6g} s has {pos.shape[0]} stations; "
                          f"at least {MIN_STATIONS_5} are needed")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(s))):
        raise SensorError(f"shape reading at t = {t:.6g} s contains NaN or inf positions")
    if np.any(np.diff(s) <= 0.0):
        raise SensorError(f"shape reading at t = {t:.6g} s: station arc lengths must increase")
    j = np.asarray(j)
    if j.shape != (n_joints,) or not np.all(np.isfinite(j)):
        raise SensorError(f"joint encoder reading at t = {t:.6g} s is not {n_joints} finite "
                          f"values (got shape {j.shape})")
