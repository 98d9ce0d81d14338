"""Pieces shared by every scenario parser: reading the TOML, typed key checks, errors.

Every scenario kind (``flexteleop.onedof.scenario`` for 1-DOF runs,
``flexteleop.ctr`` for the concentric tube robot) validate through
:class:`ScenarioReader`, so every problem is reported the same way: a
:class:`~flexteleop.errors.ScenarioError` whose message starts with the file, then
``[section] key:``.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import difflib
import importlib.resources
import math
import os
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from flexteleop.errors import FlexTeleopError, ScenarioError

__all__ = [
    "did_you_mean",
    "recording_scenario_reads",
    "ScenarioHeader",
    "ScenarioReader",
    "read_operator",
    "read_scenario_file",
    "scenario_kind",
    "shipped_scenarios",
]

#: Keys of ``[scenario]`` common to every kind.
HEADER_KEYS = ("kind", "name", "description", "duration_s")


def did_you_mean(name: str, known: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the nearest of ``known`` (difflib), else ``""``.

    Examples
    --------
    >>> did_you_mean("poison_ratio", ["poisson_ratio", "length_m"])
    "; did you mean 'poisson_ratio'?"
    >>> did_you_mean("colour", ["poisson_ratio", "length_m"])
    ''
    """
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


@dataclasses.dataclass(frozen=True)
class ScenarioHeader:
    """The common part of ``[scenario]``: name (a file stem), description, duration (s)."""

    name: str
    description: str
    duration_s: float


class ScenarioReader:
    """Typed access to a parsed TOML mapping; every failure names file, section and key.

    Parameters
    ----------
    source : str
        File name used in messages.
    data : mapping
        The parsed TOML document.
    """

    def __init__(self, source: str, data: Mapping[str, Any]) -> None:
        self.source = source
        self.data = data

    # -- errors and structure --------------------------------------------------------
    def fail(self, section: str, key: str | None, msg: str) -> ScenarioError:
        """The error for ``[section] key`` (``key`` None: the section itself)."""
        where = f"[{section}]" + (f" {key}" if key else "")
        return ScenarioError(f"{self.source}: {where}: {msg}")

    def check_sections(self, allowed: Sequence[str], required: Sequence[str]) -> None:
        """Reject unknown top-level sections and report the first missing one."""
        unknown = sorted(set(self.data) - set(allowed))
        if unknown:
            raise ScenarioError(f"{self.source}: unknown section [{unknown[0]}] "
                                f"(known: {', '.join(allowed)})"
                                f"{did_you_mean(unknown[0], allowed)}")
        for name in required:
            if name not in self.data:
                raise ScenarioError(f"{self.source}: missing section [{name}]")

    def table(self, section: str, value: Any, allowed: Sequence[str] | None
              ) -> dict[str, Any]:
        """``value`` as a table whose keys are all in ``allowed`` (None: any keys, for
        typed tables whose keys depend on their ``type``)."""
        if not isinstance(value, dict):
            raise self.fail(section, None, "must be a table")
        unknown = [] if allowed is None else sorted(set(value) - set(allowed))
        if unknown:
            raise self.fail(section, unknown[0],
                            f"unknown key (known: {', '.join(allowed or ())})"
                            f"{did_you_mean(unknown[0], allowed or ())}")
        return dict(value)

    def section(self, name: str, allowed: Sequence[str]) -> dict[str, Any]:
        """Top-level section ``name`` (empty if absent) with keys in ``allowed``."""
        return self.table(name, self.data.get(name, {}), allowed)

    def required(self, section: str, fields: Mapping[str, Any], key: str,
                 hint: str = "") -> Any:
        """``fields[key]``, or the error that it is missing."""
        if key not in fields:
            raise self.fail(section, key, "missing" + (f" ({hint})" if hint else ""))
        return fields[key]

    # -- scalars -----------------------------------------------------------------------
    def number(self, section: str, key: str, value: Any) -> float:
        """A finite TOML integer or float (booleans are not numbers)."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(section, key, f"must be a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise self.fail(section, key, f"must be finite, got {value}")
        return float(value)

    def positive(self, section: str, key: str, value: Any) -> float:
        """A finite number > 0."""
        x = self.number(section, key, value)
        if x <= 0:
            raise self.fail(section, key, f"must be > 0, got {x}")
        return x

    def nonnegative(self, section: str, key: str, value: Any) -> float:
        """A finite number >= 0."""
        x = self.number(section, key, value)
        if x < 0:
            raise self.fail(section, key, f"must be >= 0, got {x}")
        return x

    def integer(self, section: str, key: str, value: Any, minimum: int) -> int:
        """A TOML integer >= ``minimum``."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(section, key, f"must be an integer, got {value!r}")
        if value < minimum:
            raise self.fail(section, key, f"must be >= {minimum}, got {value}")
        return int(value)

    def boolean(self, section: str, key: str, value: Any) -> bool:
        """``true`` or ``false``."""
        if not isinstance(value, bool):
            raise self.fail(section, key, f"must be true or false, got {value!r}")
        return value

    def string(self, section: str, key: str, value: Any, choices: Sequence[str] | None = None
               ) -> str:
        """A string, optionally one of ``choices``."""
        if not isinstance(value, str):
            raise self.fail(section, key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(section, key, f"unknown value {value!r} (known: {', '.join(choices)})")
        return value

    def vector(self, section: str, key: str, value: Any, length: int | None = None
               ) -> tuple[float, ...]:
        """A list of finite numbers (of ``length`` entries when given)."""
        if not isinstance(value, list):
            raise self.fail(section, key, f"must be a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise self.fail(section, key, f"must have {length} entries, got {len(value)}")
        return tuple(self.number(section, key, v) for v in value)

    def numbers(self, section: str, key: str, value: Any) -> float | tuple[float, ...]:
        """A number or a list of numbers (the class it is given to checks the length)."""
        if isinstance(value, list):
            return self.vector(section, key, value)
        return self.number(section, key, value)

    def file_stem(self, section: str, key: str, value: Any) -> str:
        """A string usable as an output file name stem."""
        name = self.string(section, key, value)
        if not name or any(ch in name for ch in "/\\:") or name.startswith("."):
            raise self.fail(section, key, f"not usable as a file name: {name!r}")
        return name

    # -- composite -----------------------------------------------------------------------
    def header(self, extra: Sequence[str] = ()) -> tuple[ScenarioHeader, dict[str, Any]]:
        """Parse ``[scenario]``: the common keys, and the kind-specific ``extra`` ones
        returned unparsed."""
        sc = self.section("scenario", HEADER_KEYS + tuple(extra))
        name = self.file_stem("scenario", "name", self.required("scenario", sc, "name"))
        description = self.string("scenario", "description", sc.get("description", ""))
        duration = self.positive("scenario", "duration_s",
                                 self.required("scenario", sc, "duration_s"))
        rest = {k: v for k, v in sc.items() if k not in HEADER_KEYS}
        return ScenarioHeader(name, description, duration), rest

    def build(self, section: str, cls: type, fields: Mapping[str, Any],
              also_known: Sequence[str] = ("type",), **fixed: Any) -> Any:
        """Instantiate the dataclass ``cls`` from TOML fields, with type checks.

        Fields annotated ``bool`` take true/false; ``ArrayLike`` or ``tuple`` fields take
        a number or a list of numbers; all others a number. ``fixed`` keyword arguments
        are passed through unchecked. A :class:`~flexteleop.errors.FlexTeleopError`
        raised by ``cls`` (e.g. a negative stiffness) is reported under the key it names.
        """
        known = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in fixed}
        kwargs: dict[str, Any] = dict(fixed)
        for key, value in fields.items():
            if key not in known:
                names = ", ".join([*also_known, *known])
                raise self.fail(section, key, f"unknown key for {cls.__name__} (known: {names})"
                                f"{did_you_mean(key, [*also_known, *known])}")
            kind = str(known[key].type)
            if kind in ("bool", str(bool)):
                kwargs[key] = self.boolean(section, key, value)
            elif "ArrayLike" in kind or "tuple" in kind:
                kwargs[key] = self.numbers(section, key, value)
            else:
                kwargs[key] = self.number(section, key, value)
        for f in known.values():
            if (f.name not in kwargs and f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING):
                raise self.fail(section, f.name, f"missing (needed by {cls.__name__})")
        return self.construct(section, cls, **kwargs)

    def construct(self, section: str, factory: Any, *args: Any, **kwargs: Any) -> Any:
        """Call ``factory``; a FlexTeleopError it raises is reported under the key it names."""
        try:
            return factory(*args, **kwargs)
        except FlexTeleopError as exc:
            name = getattr(exc, "name", None)
            message = str(exc)
            if name and message.startswith(f"{name}: "):  # the key is named once already
                message = message[len(name) + 2 :]
            raise self.fail(section, name, message) from None


def scenario_kind(data: Mapping[str, Any], source: str = "<string>",
                  known: Sequence[str] | None = None) -> str:
    """The kind of a parsed scenario: ``[scenario] kind``, default ``"1dof"``.

    ``known`` lists the accepted kinds (default: any string).
    """
    sc = data.get("scenario", {})
    if not isinstance(sc, dict) or "kind" not in sc:
        return "1dof"
    return ScenarioReader(source, data).string("scenario", "kind", sc["kind"], known)


def shipped_scenarios() -> list[str]:
    """Names of the scenario files shipped with flexteleop (``flexteleop/scenarios``)."""
    root = importlib.resources.files("flexteleop.scenarios")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


_READS: contextvars.ContextVar[list[dict[str, str]] | None] = contextvars.ContextVar(
    "flexteleop_scenario_reads", default=None)


@contextlib.contextmanager
def recording_scenario_reads() -> Iterator[list[dict[str, str]]]:
    """Collect ``{"source", "toml"}`` of every scenario file read inside the block (for
    the provenance of output files, docs/outputs.md)."""
    reads: list[dict[str, str]] = []
    token = _READS.set(reads)
    try:
        yield reads
    finally:
        _READS.reset(token)


def read_scenario_file(path_or_name: str | os.PathLike[str]
                       ) -> tuple[dict[str, Any], str, Path | None]:
    """Read and parse a scenario file, or a shipped one by name.

    Returns
    -------
    data : dict
        The parsed TOML document.
    source : str
        Name for messages (the path, or ``<name>.toml`` for a shipped file).
    base_dir : Path or None
        Folder of the file (relative data paths resolve there); None if shipped.

    Raises
    ------
    ScenarioError
        Missing or unreadable file, invalid TOML.
    """
    path = Path(path_or_name)
    base: Path | None
    if not path.exists() and str(path_or_name) in shipped_scenarios():
        res = importlib.resources.files("flexteleop.scenarios") / f"{path_or_name}.toml"
        text, source, base = res.read_text(encoding="utf-8"), f"{path_or_name}.toml", None
    else:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            known = ", ".join(shipped_scenarios())
            raise ScenarioError(f"{path}: cannot read scenario ({exc.strerror}); "
                                f"shipped scenarios: {known}") from None
        source, base = str(path), path.parent
    reads = _READS.get()
    if reads is not None and not any(r["source"] == source for r in reads):
        reads.append({"source": source, "toml": text})
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    return data, source, base


def read_operator(rd: ScenarioReader, section: str, fields: Mapping[str, Any],
                  base_dir: str | os.PathLike[str] | None, also_known: Sequence[str] = ("type",)
                  ) -> Any:
    """A 1-DOF operator force profile from a table with ``type`` (``OPERATORS``) and the
    fields of that class; a ``samples`` profile reads ``csv`` (relative to ``base_dir``)."""
    from flexteleop.operators import OPERATORS, SampledForce

    fields = dict(fields)
    op_type = rd.string(section, "type",
                        rd.required(section, fields, "type", f"one of {', '.join(OPERATORS)}"),
                        tuple(OPERATORS))
    del fields["type"]
    if op_type != "samples":
        return rd.build(section, OPERATORS[op_type], fields, also_known)
    if set(fields) != {"csv"}:
        extra = sorted(set(fields) - {"csv"})
        raise rd.fail(section, extra[0] if extra else "csv",
                      "a 'samples' operator takes exactly one key, csv")
    csv_path = Path(rd.string(section, "csv", fields["csv"]))
    if not csv_path.is_absolute() and base_dir is not None:
        csv_path = Path(base_dir) / csv_path
    return SampledForce.from_csv(csv_path)
