"""Parameters of the 1-DOF flexible teleoperator (paper Sec. II-A, III).

Field names are the paper's symbols so that users can read the code beside the
equations. All values are SI. The defaults are the paper's Sec. III values, with the
gain units read as reading note 2 (docs/reading-notes.md) says: kc1, kc3 multiply positions (N/m);
kc2, kc4, c1, c multiply velocities (N·s/m).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

from flexteleop._validation import check_physical
from flexteleop.errors import UnknownNameError

__all__ = [
    "PAPER_PARAMETER_NAMES",
    "ControllerGains",
    "MasterParams",
    "SlaveParams",
    "TeleoperatorParams",
]


def _validate(obj: object, positive: tuple[str, ...], nonnegative: tuple[str, ...]) -> None:
    # Frozen dataclass: store the coerced float back through object.__setattr__.
    for name in positive:
        object.__setattr__(obj, name, check_physical(name, getattr(obj, name)))
    for name in nonnegative:
        object.__setattr__(obj, name, check_physical(name, getattr(obj, name), allow_zero=True))


@dataclass(frozen=True)
class MasterParams:
    """Rigid 1-DOF master arm, eq. (2): ``m p̈ + c ṗ = fm + fh``.

    Parameters
    ----------
    m : float
        Master mass, kg (> 0).
    c : float
        Master viscous damping, N·s/m (>= 0).
    """

    m: float = 0.5
    c: float = 3.0

    def __post_init__(self) -> None:
        _validate(self, ("m",), ("c",))


@dataclass(frozen=True)
class SlaveParams:
    """Flexible 1-DOF slave arm, eq. (1).

    ``m1 q̈1 + c1 q̇1 = −fl + fs``, ``m2 q̈2 + c2 q̇2 = fl + fe``, ``fl = kl (q1 − q2)``.

    Parameters
    ----------
    m1 : float
        Actuator mass, kg (> 0).
    c1 : float
        Actuator viscous damping, N·s/m (>= 0).
    m2 : float
        Tip mass (link inertia lumped at the tip), kg (> 0).
    c2 : float
        Tip viscous damping, N·s/m (>= 0).
    kl : float
        Link stiffness, N/m (> 0).
    """

    m1: float = 1.0
    c1: float = 3.0
    m2: float = 0.1
    c2: float = 0.0
    kl: float = 200.0

    def __post_init__(self) -> None:
        _validate(self, ("m1", "m2", "kl"), ("c1", "c2"))


@dataclass(frozen=True)
class ControllerGains:
    """Position-exchange controller gains, eqs. (3) and (5).

    Parameters
    ----------
    kc1 : float
        Master position gain on ``p − q2``, N/m (> 0).
    kc2 : float
        Master velocity gain on ``ṗ − q̇2``, N·s/m (>= 0).
    kc3 : float
        Slave actuator position gain on ``q1 − qd1``, N/m (> 0).
    kc4 : float
        Slave actuator velocity gain on ``q̇1 − q̇d1``, N·s/m (>= 0).

    Notes
    -----
    The conventional controller uses (kc1, kc2) on both sides of its symmetric
    coupling (reading note 5 (docs/reading-notes.md)); kc3 and kc4 belong to the proposed one.
    """

    kc1: float = 5000.0
    kc2: float = 5000.0
    kc3: float = 300.0
    kc4: float = 300.0

    def __post_init__(self) -> None:
        _validate(self, ("kc1", "kc3"), ("kc2", "kc4"))


_GROUPS: dict[str, str] = {
    **{f.name: "master" for f in dataclasses.fields(MasterParams)},
    **{f.name: "slave" for f in dataclasses.fields(SlaveParams)},
    **{f.name: "gains" for f in dataclasses.fields(ControllerGains)},
}

#: Paper symbols accepted by :meth:`TeleoperatorParams.with_overrides` (``ke`` is the
#: environment's and is handled by the environment model, not here).
PAPER_PARAMETER_NAMES: tuple[str, ...] = (*_GROUPS, "ke")


@dataclass(frozen=True)
class TeleoperatorParams:
    """Master, slave and controller gains of the 1-DOF teleoperator.

    Examples
    --------
    >>> p = TeleoperatorParams.paper().with_overrides({"kl": 400.0})
    >>> p.slave.kl, p.gains.kc3
    (400.0, 300.0)
    """

    master: MasterParams = field(default_factory=MasterParams)
    slave: SlaveParams = field(default_factory=SlaveParams)
    gains: ControllerGains = field(default_factory=ControllerGains)

    @classmethod
    def paper(cls) -> TeleoperatorParams:
        """The values of the paper's Sec. III (the defaults)."""
        return cls()

    def with_overrides(self, overrides: Mapping[str, float]) -> TeleoperatorParams:
        """Return a copy with parameters replaced by paper name (``m, c, m1, ..., kc4``).

        Raises
        ------
        UnknownNameError
            If a name is not one of the model or gain symbols.
        ParameterError
            If a value is non-physical or non-finite.
        """
        parts: dict[str, dict[str, float]] = {"master": {}, "slave": {}, "gains": {}}
        for name, value in overrides.items():
            group = _GROUPS.get(name)
            if group is None:
                raise UnknownNameError("parameter", name, tuple(_GROUPS))
            parts[group][name] = value
        return TeleoperatorParams(
            master=dataclasses.replace(self.master, **parts["master"]),
            slave=dataclasses.replace(self.slave, **parts["slave"]),
            gains=dataclasses.replace(self.gains, **parts["gains"]),
        )

    def as_dict(self) -> dict[str, float]:
        """All parameters flat, by paper name."""
        return {
            **dataclasses.asdict(self.master),
            **dataclasses.asdict(self.slave),
            **dataclasses.asdict(self.gains),
        }
