"""CRTK messages over UDP: one JSON object per datagram (the protocol of ``docs/devices.md``).

Names follow the Collaborative Robotics Toolkit (CRTK) used by the dVRK, and the layout
its socket streamer uses: the CRTK name as key, and a value with ``Timestamp`` (s),
``Valid`` and the payload. SI units, in the master's base frame.

From the master (client) to the server::

    {"seq": 17, "measured_cp": {"Timestamp": 12.345, "Valid": true,
       "Position": {"Translation": [0.01, 0.0, 0.05], "Rotation": [[1,0,0],[0,1,0],[0,0,1]]}},
     "measured_cv": {"Timestamp": 12.345, "Valid": true,
       "Velocity": [0, 0, 0], "AngularVelocity": [0, 0, 0]}}      (measured_cv optional)
    {"seq": 3, "state_command": "enable"}       (enable | disable | pause | resume)

From the server to the master, once per tick::

    {"seq": k, "servo_cf": {"Timestamp": t, "Valid": true, "Force": [fx, fy, fz],
       "Torque": [0, 0, 0]}, "operating_state": "ENABLED"}

:func:`decode_master_message` checks a datagram completely and either returns a
:class:`MasterMessage` or raises :class:`BadMessage` whose ``kind`` is one of
:data:`DROP_KINDS`; :class:`SequenceTracker` then rejects stale and duplicate ``seq``
per sender. Nothing here raises anything else on any input.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from flexteleop.errors import FlexTeleopError

__all__ = [
    "DROP_KINDS",
    "MAX_DATAGRAM_BYTES",
    "OPERATING_STATES",
    "STATE_COMMANDS",
    "BadMessage",
    "MasterMessage",
    "ServoReply",
    "SequenceTracker",
    "decode_master_message",
    "decode_servo_reply",
    "encode_master_message",
    "encode_servo_reply",
    "encode_state_command",
]

#: Datagrams longer than this (bytes) are dropped as ``oversized``.
MAX_DATAGRAM_BYTES = 4096
#: Values of ``state_command``.
STATE_COMMANDS: tuple[str, ...] = ("enable", "disable", "pause", "resume")
#: Values of ``operating_state``.
OPERATING_STATES: tuple[str, ...] = ("DISABLED", "ENABLED", "PAUSED", "FAULT")
#: Why a datagram was dropped. ``malformed``: not UTF-8 JSON, not an object, a missing
#: or mistyped field, an unknown ``state_command``; ``non_finite``: NaN, Infinity or a
#: number that overflows; ``wrong_size``: a vector or matrix of the wrong shape;
#: ``unknown_key``: a key the protocol does not define; ``oversized``: longer than
#: :data:`MAX_DATAGRAM_BYTES`; ``stale`` / ``duplicate``: ``seq`` lower than / equal to
#: the last accepted from that sender; ``invalid``: ``"Valid": false``.
DROP_KINDS: tuple[str, ...] = ("malformed", "non_finite", "wrong_size", "unknown_key",
                               "oversized", "stale", "duplicate", "invalid")

_TOP_KEYS = frozenset({"seq", "measured_cp", "measured_cv", "state_command"})
_CP_KEYS = frozenset({"Timestamp", "Valid", "Position"})
_POS_KEYS = frozenset({"Translation", "Rotation"})
_CV_KEYS = frozenset({"Timestamp", "Valid", "Velocity", "AngularVelocity"})
_CF_KEYS = frozenset({"Timestamp", "Valid", "Force", "Torque"})
_REPLY_KEYS = frozenset({"seq", "servo_cf", "operating_state"})


class BadMessage(FlexTeleopError):
    """A datagram that breaks the protocol; ``kind`` is one of :data:`DROP_KINDS`."""

    def __init__(self, kind: str, detail: str) -> None:
        self.kind = kind
        super().__init__(f"{kind}: {detail}")


@dataclass(frozen=True)
class MasterMessage:
    """One checked message from a master.

    Attributes
    ----------
    seq : int
        The sender's counter.
    timestamp : float or None
        ``measured_cp.Timestamp``, s (sender's clock), if a pose was sent.
    position : tuple of 3 float or None
        ``measured_cp.Position.Translation``, m.
    rotation : tuple of 9 float or None
        ``measured_cp.Position.Rotation``, row-major (3, 3), if sent.
    velocity : tuple of 3 float or None
        ``measured_cv.Velocity``, m/s.
    angular_velocity : tuple of 3 float or None
        ``measured_cv.AngularVelocity``, rad/s.
    state_command : str or None
        One of :data:`STATE_COMMANDS`.
    """

    seq: int
    timestamp: float | None = None
    position: tuple[float, float, float] | None = None
    rotation: tuple[float, ...] | None = None
    velocity: tuple[float, float, float] | None = None
    angular_velocity: tuple[float, float, float] | None = None
    state_command: str | None = None


@dataclass(frozen=True)
class ServoReply:
    """One checked reply of the server: ``seq``, ``servo_cf`` force (N) and the state."""

    seq: int
    timestamp: float
    force: tuple[float, float, float]
    operating_state: str


def _reject_constant(name: str) -> float:
    raise BadMessage("non_finite", f"{name} is not a finite number")


def _loads(data: bytes) -> dict[str, Any]:
    if len(data) > MAX_DATAGRAM_BYTES:
        raise BadMessage("oversized", f"{len(data)} bytes > {MAX_DATAGRAM_BYTES}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise BadMessage("malformed", "not UTF-8") from None
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except BadMessage:
        raise
    except (ValueError, RecursionError):
        raise BadMessage("malformed", "not JSON") from None
    if not isinstance(obj, dict):
        raise BadMessage("malformed", "not a JSON object")
    return obj


def _keys(obj: dict[str, Any], allowed: frozenset[str], where: str) -> None:
    extra = set(obj) - allowed
    if extra:
        raise BadMessage("unknown_key", f"{where}: {sorted(extra)[0]!r}")


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise BadMessage("malformed", f"{where} is not a number")
    try:
        x = float(v)
    except OverflowError:
        raise BadMessage("non_finite", f"{where} overflows") from None
    if not math.isfinite(x):
        raise BadMessage("non_finite", f"{where} is not finite")
    return x


def _vector(v: Any, n: int, where: str) -> tuple[float, ...]:
    if type(v) is not list:
        raise BadMessage("malformed", f"{where} is not a list")
    if len(v) != n:
        raise BadMessage("wrong_size", f"{where} has {len(v)} values, needs {n}")
    for x in v:
        # fast path for finite floats (x - x is 0.0 unless x is inf or nan); anything
        # else (ints, bools, strings, huge ints) goes through the full check
        if type(x) is not float or x - x != 0.0:
            return tuple(_number(y, where) for y in v)
    return tuple(v)


def _seq(obj: dict[str, Any]) -> int:
    s = obj.get("seq")
    if isinstance(s, bool) or not isinstance(s, int) or s < 0:
        raise BadMessage("malformed", "seq must be an integer >= 0")
    return int(s)


def _stamped(obj: Any, keys: frozenset[str], name: str) -> tuple[float, bool]:
    if not isinstance(obj, dict):
        raise BadMessage("malformed", f"{name} is not an object")
    _keys(obj, keys, name)
    for k in ("Timestamp", "Valid"):
        if k not in obj:
            raise BadMessage("malformed", f"{name}.{k} missing")
    if not isinstance(obj["Valid"], bool):
        raise BadMessage("malformed", f"{name}.Valid is not true/false")
    return _number(obj["Timestamp"], f"{name}.Timestamp"), bool(obj["Valid"])


def decode_master_message(data: bytes) -> MasterMessage:
    """Check one datagram from a master (protocol in the module docstring).

    Parameters
    ----------
    data : bytes
        The datagram.

    Returns
    -------
    MasterMessage

    Raises
    ------
    BadMessage
        With ``kind`` in :data:`DROP_KINDS` (never another exception).
    """
    obj = _loads(data)
    _keys(obj, _TOP_KEYS, "message")
    seq = _seq(obj)
    fields: dict[str, Any] = {}
    invalid = False
    if "measured_cp" in obj:
        cp = obj["measured_cp"]
        ts, valid = _stamped(cp, _CP_KEYS, "measured_cp")
        pos = cp.get("Position")
        if not isinstance(pos, dict) or "Translation" not in pos:
            raise BadMessage("malformed", "measured_cp.Position.Translation missing")
        _keys(pos, _POS_KEYS, "measured_cp.Position")
        fields["position"] = _vector(pos["Translation"], 3, "Translation")
        if "Rotation" in pos:
            rot = pos["Rotation"]
            if not isinstance(rot, list):
                raise BadMessage("malformed", "Rotation is not a list of rows")
            if len(rot) != 3:
                raise BadMessage("wrong_size", f"Rotation has {len(rot)} rows, needs 3")
            fields["rotation"] = tuple(x for row in rot for x in _vector(row, 3, "Rotation"))
        fields["timestamp"] = ts
        invalid |= not valid
    if "measured_cv" in obj:
        cv = obj["measured_cv"]
        _, valid = _stamped(cv, _CV_KEYS, "measured_cv")
        if "Velocity" not in cv:
            raise BadMessage("malformed", "measured_cv.Velocity missing")
        fields["velocity"] = _vector(cv["Velocity"], 3, "Velocity")
        if "AngularVelocity" in cv:
            fields["angular_velocity"] = _vector(cv["AngularVelocity"], 3, "AngularVelocity")
        invalid |= not valid
    if "state_command" in obj:
        cmd = obj["state_command"]
        if cmd not in STATE_COMMANDS:
            raise BadMessage("malformed", f"state_command {cmd!r} is not one of "
                             f"{', '.join(STATE_COMMANDS)}")
        fields["state_command"] = cmd
    if not fields:
        raise BadMessage("malformed", "no measured_cp, measured_cv or state_command")
    if invalid:
        raise BadMessage("invalid", "Valid is false")
    return MasterMessage(seq, **fields)


class SequenceTracker:
    """Per-sender ``seq``: accepts only a ``seq`` greater than the last accepted one."""

    def __init__(self) -> None:
        self._last: dict[Any, int] = {}

    def check(self, sender: Any, seq: int) -> None:
        """Accept ``seq`` from ``sender`` or raise :class:`BadMessage` (stale/duplicate)."""
        last = self._last.get(sender)
        if last is not None:
            if seq == last:
                raise BadMessage("duplicate", f"seq {seq} again")
            if seq < last:
                raise BadMessage("stale", f"seq {seq} after {last}")
        self._last[sender] = seq

    def forget(self, sender: Any) -> None:
        """Start ``sender`` afresh (its counter may restart)."""
        self._last.pop(sender, None)


def _f(x: float) -> float:
    return float(x) + 0.0  # no negative zeros on the wire


def encode_master_message(seq: int, t: float, position: Any, velocity: Any = None) -> bytes:
    """``measured_cp`` (and ``measured_cv`` if ``velocity`` is given), identity rotation.

    Parameters
    ----------
    seq : int
        The sender's counter.
    t : float
        Timestamp, s.
    position : sequence of 3 float
        m.
    velocity : sequence of 3 float, optional
        m/s.
    """
    msg: dict[str, Any] = {
        "seq": int(seq),
        "measured_cp": {"Timestamp": float(t), "Valid": True,
                        "Position": {"Translation": [_f(v) for v in position],
                                     "Rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}},
    }
    if velocity is not None:
        msg["measured_cv"] = {"Timestamp": float(t), "Valid": True,
                              "Velocity": [_f(v) for v in velocity],
                              "AngularVelocity": [0.0, 0.0, 0.0]}
    return json.dumps(msg, separators=(",", ":")).encode()


def encode_state_command(seq: int, command: str) -> bytes:
    """``{"seq": seq, "state_command": command}``."""
    if command not in STATE_COMMANDS:
        raise BadMessage("malformed", f"state_command {command!r}")
    return json.dumps({"seq": int(seq), "state_command": command}).encode()


def encode_servo_reply(seq: int, t: float, force: Any, state: str) -> bytes:
    """The server's reply: ``servo_cf`` with ``Force`` (N) and ``operating_state``.

    Raises
    ------
    BadMessage
        ``non_finite`` if the time or a force component is NaN or infinite.
    """
    vals = (float(t), _f(force[0]), _f(force[1]), _f(force[2]))
    if not all(math.isfinite(v) for v in vals):
        raise BadMessage("non_finite", "servo_cf must be finite")
    if state in OPERATING_STATES:
        # the hot path (once per tick): repr of a finite float is valid JSON
        return (f'{{"seq":{int(seq)},"servo_cf":{{"Timestamp":{vals[0]!r},"Valid":true,'
                f'"Force":[{vals[1]!r},{vals[2]!r},{vals[3]!r}],"Torque":[0.0,0.0,0.0]}},'
                f'"operating_state":"{state}"}}').encode()
    return json.dumps(
        {"seq": int(seq),
         "servo_cf": {"Timestamp": float(t), "Valid": True,
                      "Force": [_f(force[0]), _f(force[1]), _f(force[2])],
                      "Torque": [0.0, 0.0, 0.0]},
         "operating_state": state},
        separators=(",", ":"),
    ).encode()


def decode_servo_reply(data: bytes) -> ServoReply:
    """Check one reply of the server (what a device bridge does).

    Raises
    ------
    BadMessage
        With ``kind`` in :data:`DROP_KINDS`.
    """
    obj = _loads(data)
    _keys(obj, _REPLY_KEYS, "reply")
    seq = _seq(obj)
    cf = obj.get("servo_cf")
    ts, valid = _stamped(cf, _CF_KEYS, "servo_cf")
    if not isinstance(cf, dict):  # (already refused by _stamped; narrows the type)
        raise BadMessage("malformed", "servo_cf is not an object")
    if "Force" not in cf:
        raise BadMessage("malformed", "servo_cf.Force missing")
    force = _vector(cf["Force"], 3, "Force")
    if "Torque" in cf:
        _vector(cf["Torque"], 3, "Torque")
    state = obj.get("operating_state")
    if state not in OPERATING_STATES:
        raise BadMessage("malformed", f"operating_state {state!r}")
    if not valid:
        raise BadMessage("invalid", "Valid is false")
    return ServoReply(seq, ts, (force[0], force[1], force[2]), str(state))
