"""Campaign files (TOML), checked on load, and their expansion into cases.

A campaign is a base scenario (a shipped scenario name or a scenario file), axes over
any key of that scenario file, seeds, and the metrics to collect. Expanding it gives
:class:`Case` objects: plain, picklable data (the base scenario's parsed TOML, the
overrides of this case, the seed) from which :func:`flexteleop.campaigns.run_case`
builds and runs the scenario. The file format is in ``docs/campaigns.md``::

    [campaign]
    name = "digital-1dof"              # output tables are named after it
    description = "..."
    scenario = "fig3"                  # shipped scenario name, or a path (relative to
                                       # this file)
    metrics = ["stable_bool", "spectral_radius_1", "tracking_rms_m"]
    seeds = [0]                        # or repeats = 3 (seeds 0, 1, 2); default [0]
    seed_key = "sensor.seed"           # scenario key that receives the seed (default:
                                       # sensor.seed if the scenario takes one there)
    # runner = "package.module:function"   # optional, replaces running the scenario
    # runner_options = { ... }             # passed to that runner

    [fixed]                            # overrides applied to every case
    "scenario.duration_s" = 2.0
    operator = { type = "constant", value = 1.0 }   # a whole table is replaced

    [axes]                             # a full grid over these (Cartesian product)
    "environment.ke" = { log = { start = 100.0, stop = 1e5, num = 9 } }
    "controller.rate_hz" = [1000.0, 2000.0, 5000.0]
    "params.kc2" = { grid = { start = 10.0, stop = 100.0, num = 4 } }

    [sample]                           # optional: n points sampled jointly, crossed
    method = "lhs"                     # with the grid; lhs | random
    n = 16
    seed = 0
    [sample.axes]
    "params.kc1" = { low = 1e3, high = 1e4, scale = "log" }   # scale: linear | log

Axis keys are dotted paths into the scenario file (``section.key`` or deeper, e.g.
``environment.inclusion.k_hard``). Every problem raises
:class:`~flexteleop.errors.ScenarioError` naming the campaign file, the section and
the key.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import importlib.resources
import itertools
import json
import math
import os
import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from flexteleop.errors import FlexTeleopError, ScenarioError
from flexteleop.scenarios._reader import ScenarioReader, read_scenario_file, scenario_kind

__all__ = [
    "Axis",
    "Campaign",
    "Case",
    "apply_overrides",
    "case_id",
    "load_campaign",
    "parse_campaign",
    "shipped_campaigns",
]

_SECTIONS = ("campaign", "fixed", "axes", "sample", "plot")
_CAMPAIGN_KEYS = ("name", "description", "scenario", "metrics", "seeds", "repeats",
                  "seed_key", "runner", "runner_options")
_PLOT_KEYS = ("metric", "x", "y", "boundary", "log_x", "log_y")
#: ``seed_key`` of a campaign that names none, when its base scenario takes a seed there
#: (a scenario that refuses it has no randomness: no seed key).
DEFAULT_SEED_KEY = "sensor.seed"
#: Analytic boundaries a ``[plot] boundary`` may name.
BOUNDARIES = ("digital-stability",)
_MAX_CASES = 2_000_000
#: Campaigns with at most this many combinations of axis values have every one checked
#: at load (:func:`_check_values`).
CHECK_ALL_LIMIT = 20_000


class CampaignScenario(Protocol):
    """What a campaign asks of a parsed scenario of any kind."""

    settling_fraction: float  # settling band of the ``settling_time_s`` metric, 1

    def check(self) -> None:
        """Raise what :meth:`run` would refuse before it computes anything."""

    def run(self) -> Any:
        """Simulate; the result satisfies :class:`~flexteleop.campaigns._metrics.CampaignResult`."""


@dataclasses.dataclass(frozen=True)
class Axis:
    """One campaign axis: a dotted scenario key and its values (in order)."""

    key: str
    values: tuple[Any, ...]
    log: bool = False


@dataclasses.dataclass(frozen=True)
class Case:
    """One unit of work: plain, picklable data from which a run is built.

    Attributes
    ----------
    campaign : str
        Campaign name.
    index : int
        Position in the campaign's expansion (grid order, then sample, then seed).
    kind : str
        Scenario kind of the base (``"1dof"``, ``"ctr"``).
    base : dict
        The base scenario's parsed TOML with the ``[fixed]`` overrides applied.
    source : str
        Base scenario's file (for messages).
    base_dir : str or None
        Folder for relative data files of the base scenario.
    overrides : tuple of (str, value)
        This case's axis values, by dotted key, in axis order.
    seed : int
        Repeat seed (written into ``seed_key`` when that is set).
    seed_key : str or None
        Dotted scenario key that receives the seed.
    metrics : tuple of str
        Metric names (:data:`flexteleop.campaigns.METRICS`).
    runner : str or None
        ``"module:function"`` replacing the scenario's run (see :func:`run_case`).
    runner_options : dict
        Passed to a custom runner.
    base_digest : str
        :func:`base_digest` of ``base`` (computed when empty); a campaign computes it
        once for all its cases.
    """

    campaign: str
    index: int
    kind: str
    base: dict[str, Any]
    source: str
    base_dir: str | None
    overrides: tuple[tuple[str, Any], ...]
    seed: int
    seed_key: str | None
    metrics: tuple[str, ...]
    runner: str | None = None
    runner_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    base_digest: str = ""

    @functools.cached_property
    def id(self) -> str:
        """Content hash (:func:`case_id`), 16 hex digits (computed once)."""
        return case_id(self)

    def scenario_data(self) -> dict[str, Any]:
        """The scenario TOML mapping of this case (base + overrides + seed)."""
        items = list(self.overrides)
        if self.seed_key is not None:
            items.append((self.seed_key, self.seed))
        return apply_overrides(self.base, items)


def _canonical(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj
    # numpy scalars and the like
    if hasattr(obj, "item"):
        return _canonical(obj.item())
    raise TypeError(f"not plain data: {obj!r}")


def _digest(obj: Any) -> str:
    text = json.dumps(_canonical(obj), sort_keys=True, separators=(",", ":"),
                      allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def base_digest(base: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON (sorted keys) of a base scenario mapping."""
    return _digest(base)


def case_id(case: Case) -> str:
    """Stable content hash of a case: sha256 of its canonical JSON, 16 hex digits.

    It covers everything that decides the row (base scenario data, overrides, seed and
    seed key, metrics, runner and its options), not the campaign name or the index,
    so the same case in a reordered or extended campaign keeps its id.
    """
    content = {
        "kind": case.kind, "base": case.base_digest or base_digest(case.base),
        "base_dir": case.base_dir,
        "overrides": [[k, v] for k, v in case.overrides], "seed": case.seed,
        "seed_key": case.seed_key, "metrics": list(case.metrics), "runner": case.runner,
        "runner_options": case.runner_options,
    }
    return _digest(content)[:16]


def apply_overrides(data: Mapping[str, Any], items: Sequence[tuple[str, Any]]
                    ) -> dict[str, Any]:
    """A deep copy of ``data`` with each dotted ``key`` set to its value.

    Intermediate tables are created when missing; a table value replaces the whole
    table.

    Raises
    ------
    ScenarioError
        If a path goes through a value that is not a table.

    Examples
    --------
    >>> apply_overrides({"environment": {"ke": 1.0}}, [("environment.ke", 2.0)])
    {'environment': {'ke': 2.0}}
    """
    out = copy.deepcopy(dict(data))
    for key, value in items:
        parts = key.split(".")
        node: dict[str, Any] = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ScenarioError(f"{'.'.join(parts[: i + 1])} is not a table (in {key})")
            node = nxt
        node[parts[-1]] = copy.deepcopy(value)
    return out


@dataclasses.dataclass(frozen=True)
class PlotSpec:
    """``[plot]``: default metric and axes of ``flexteleop campaign plot``."""

    metric: str | None = None
    x: str | None = None
    y: str | None = None
    boundary: str | None = None
    log_x: bool | None = None
    log_y: bool | None = None


@dataclasses.dataclass(frozen=True)
class Campaign:
    """A validated campaign (module docstring). :meth:`cases` expands it; ``text`` is the
    file's text when it was loaded from one (:func:`load_campaign`)."""

    name: str
    description: str
    kind: str
    base: dict[str, Any]
    scenario_source: str
    base_dir: str | None
    grid_axes: tuple[Axis, ...]
    sample_axes: tuple[Axis, ...]
    seeds: tuple[int, ...]
    seed_key: str | None
    metrics: tuple[str, ...]
    runner: str | None
    runner_options: dict[str, Any]
    plot: PlotSpec
    source: str
    text: str = ""  # the campaign file's text (for the outputs' provenance)

    @property
    def axes(self) -> tuple[Axis, ...]:
        """Grid axes, then sampled axes."""
        return self.grid_axes + self.sample_axes

    @property
    def n_cases(self) -> int:
        """Number of cases of the full expansion."""
        return _count(self.grid_axes, self.sample_axes, self.seeds)

    def cases(self, limit: int | None = None) -> list[Case]:
        """The cases, in grid order (last axis fastest), then sample point, then seed;
        only the first ``limit`` when given (the others are not made)."""
        keys = [a.key for a in self.axes]
        digest = base_digest(self.base)
        out: list[Case] = []
        combos = itertools.product(_combinations(self.grid_axes, self.sample_axes), self.seeds)
        for values, seed in itertools.islice(combos, limit):
            out.append(Case(
                self.name, len(out), self.kind, self.base, self.scenario_source,
                self.base_dir, tuple(zip(keys, values, strict=True)), seed,
                self.seed_key, self.metrics, self.runner, self.runner_options, digest))
        return out


def shipped_campaigns() -> list[str]:
    """Names of the campaigns shipped with flexteleop (``flexteleop/campaigns/shipped``)."""
    root = importlib.resources.files("flexteleop.campaigns") / "shipped"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_campaign(path_or_name: str | os.PathLike[str]) -> Campaign:
    """Load and check a campaign file, or a shipped campaign by name.

    Raises
    ------
    ScenarioError
        Missing or unreadable file, invalid TOML, or any check of
        :func:`parse_campaign`.
    """
    path = Path(path_or_name)
    base: Path | None
    if not path.exists() and str(path_or_name) in shipped_campaigns():
        res = importlib.resources.files("flexteleop.campaigns") / "shipped"
        text = (res / f"{path_or_name}.toml").read_text(encoding="utf-8")
        source, base = f"{path_or_name}.toml", None
    else:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot read campaign ({exc.strerror}); shipped "
                                f"campaigns: {', '.join(shipped_campaigns())}") from None
        source, base = str(path), path.parent
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    return dataclasses.replace(parse_campaign(data, source, base), text=text)


class _CampaignReader(ScenarioReader):
    def key_path(self, section: str, key: str) -> str:
        parts = key.split(".")
        if not all(p and p.replace("_", "").isalnum() for p in parts):
            raise self.fail(section, key, "must be a dotted scenario key such as "
                            '"environment.ke" (section.key), or a section name')
        return key

    def plain(self, section: str, key: str, value: Any) -> Any:
        """A TOML value usable in a scenario: number, bool, string, list or table."""
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(section, key, f"must be finite, got {value}")
        if isinstance(value, list):
            return [self.plain(section, key, v) for v in value]
        if isinstance(value, dict):
            return {k: self.plain(section, key, v) for k, v in value.items()}
        return value

    def axis(self, key: str, spec: Any) -> Axis:
        key = self.key_path("axes", key)
        if isinstance(spec, list):
            if not spec:
                raise self.fail("axes", key, "needs at least one value")
            values = tuple(self.plain("axes", key, v) for v in spec)
            return Axis(key, _unique(self, key, values))
        table = self.table(f"axes.{key}", spec, ("values", "grid", "log"))
        if len(table) != 1:
            raise self.fail("axes", key, "give one of: a list, {values = [...]}, "
                            "{grid = {start, stop, num}} or {log = {start, stop, num}}")
        (form, body), = table.items()
        if form == "values":
            return self.axis(key, body)
        sec = f"axes.{key}.{form}"
        rng = self.table(sec, body, ("start", "stop", "num"))
        start = self.number(sec, "start", self.required(sec, rng, "start"))
        stop = self.number(sec, "stop", self.required(sec, rng, "stop"))
        num = self.integer(sec, "num", self.required(sec, rng, "num"), 1)
        if num > _MAX_CASES:  # refused before the values are made
            raise self.fail(sec, "num", f"{num} values: more than {_MAX_CASES} cases")
        if form == "log":
            if start <= 0 or stop <= 0:
                raise self.fail(sec, "start" if start <= 0 else "stop",
                                "a log range needs start > 0 and stop > 0")
            vals = _logspace(start, stop, num)
        else:
            vals = _linspace(start, stop, num)
        return Axis(key, _unique(self, key, tuple(vals)), log=form == "log")


def _linspace(a: float, b: float, n: int) -> list[float]:
    if n == 1:
        return [a]
    return [a + (b - a) * i / (n - 1) for i in range(n)]


def _logspace(a: float, b: float, n: int) -> list[float]:
    la, lb = math.log10(a), math.log10(b)
    vals = [10.0 ** v for v in _linspace(la, lb, n)]
    vals[0], vals[-1] = a, b  # the end points exactly as written
    return vals


def _unique(rd: ScenarioReader, key: str, values: tuple[Any, ...]) -> tuple[Any, ...]:
    seen: set[Any] = set()
    for v in values:
        text = v if isinstance(v, float) else json.dumps(_canonical(v), sort_keys=True)
        if text in seen:
            raise rd.fail("axes", key, f"duplicate value {v!r} (cases would repeat)")
        seen.add(text)
    return values


def _sample(rd: _CampaignReader, data: Mapping[str, Any]) -> tuple[Axis, ...]:
    if "sample" not in data:
        return ()
    sec = rd.table("sample", data["sample"], ("method", "n", "seed", "axes"))
    method = rd.string("sample", "method", sec.get("method", "lhs"), ("lhs", "random"))
    n = rd.integer("sample", "n", rd.required("sample", sec, "n"), 1)
    if n > _MAX_CASES:  # refused before the points are drawn
        raise rd.fail("sample", "n", f"{n} points: more than {_MAX_CASES} cases")
    seed = rd.integer("sample", "seed", sec.get("seed", 0), 0)
    axes_tab = rd.table("sample.axes", rd.required("sample", sec, "axes"), None)
    if not axes_tab:
        raise rd.fail("sample.axes", None, "needs at least one axis")
    bounds = []
    for key, spec in axes_tab.items():
        rd.key_path("sample.axes", key)
        s = f"sample.axes.{key}"
        t = rd.table(s, spec, ("low", "high", "scale"))
        low = rd.number(s, "low", rd.required(s, t, "low"))
        high = rd.number(s, "high", rd.required(s, t, "high"))
        scale = rd.string(s, "scale", t.get("scale", "linear"), ("linear", "log"))
        if not low < high:
            raise rd.fail(s, "high", f"must be > low = {low}, got {high}")
        if scale == "log" and low <= 0:
            raise rd.fail(s, "low", f"a log scale needs low > 0, got {low}")
        bounds.append((key, low, high, scale))
    import numpy as np
    from scipy.stats import qmc

    d = len(bounds)
    if method == "lhs":
        u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    axes = []
    for j, (key, low, high, scale) in enumerate(bounds):
        if scale == "log":
            vals = 10.0 ** (math.log10(low) + u[:, j] * (math.log10(high) - math.log10(low)))
        else:
            vals = low + u[:, j] * (high - low)
        axes.append(Axis(key, tuple(float(v) for v in vals), log=scale == "log"))
    return tuple(axes)


def _seeds(rd: _CampaignReader, sec: Mapping[str, Any]) -> tuple[int, ...]:
    if "seeds" in sec and "repeats" in sec:
        raise rd.fail("campaign", "repeats", "give seeds or repeats, not both")
    if "repeats" in sec:
        return tuple(range(rd.integer("campaign", "repeats", sec["repeats"], 1)))
    raw = sec.get("seeds", [0])
    if not isinstance(raw, list) or not raw:
        raise rd.fail("campaign", "seeds", f"must be a non-empty list of integers, got {raw!r}")
    seeds = tuple(rd.integer("campaign", "seeds", s, 0) for s in raw)
    if len(set(seeds)) != len(seeds):
        raise rd.fail("campaign", "seeds", "duplicate seed (cases would repeat)")
    return seeds


def _check_scenario(rd: ScenarioReader, section: str, key: str | None, kind: str,
                    data: Mapping[str, Any], source: str, base_dir: str | None,
                    what: str, runs: bool = True) -> None:
    """Parse ``data`` as a scenario and, when the campaign ``runs`` it (no custom runner),
    ask it what its run would refuse (``check()``, :class:`CampaignScenario`); a failure
    is reported under ``[section] key``."""
    from flexteleop.scenarios import parse_scenario

    try:
        scenario: CampaignScenario = parse_scenario(data, source, base_dir, kind=kind)
        if runs:
            scenario.check()
    except FlexTeleopError as exc:
        raise rd.fail(section, key, f"{what}: {exc}") from None


def _takes(kind: str, data: Mapping[str, Any], source: str, base_dir: str | None) -> bool:
    """The scenario parser accepts ``data``."""
    from flexteleop.scenarios import parse_scenario

    try:
        parse_scenario(data, source, base_dir, kind=kind)
    except FlexTeleopError:
        return False
    return True


def parse_campaign(data: Mapping[str, Any], source: str = "<string>",
                   base_dir: str | os.PathLike[str] | None = None) -> Campaign:
    """Check a parsed campaign mapping and build a :class:`Campaign`.

    Besides the types and ranges of every key, the case count is taken from the axes'
    lengths (at most 2,000,000), then each axis value is applied alone to the base
    scenario, parsed as a scenario and checked as its run would check it (the
    scenario's ``check()``), so that a key that does not exist or a value the scenario
    or its run refuses is reported here with its key. When the campaign has at most
    :data:`CHECK_ALL_LIMIT` combinations of axis values, every combination is checked
    too (larger campaigns: a refused combination is a failed row).

    The parameters are those of the scenario parser
    :func:`flexteleop.scenarios.parse_scenario`; ``base_dir`` is where a relative
    ``scenario`` path resolves.

    Raises
    ------
    ScenarioError
        Naming the campaign file, the section and the key.
    """
    from flexteleop.campaigns._metrics import METRICS

    rd = _CampaignReader(source, data)
    rd.check_sections(_SECTIONS, ("campaign",))
    sec = rd.section("campaign", _CAMPAIGN_KEYS)
    name = rd.file_stem("campaign", "name", rd.required("campaign", sec, "name"))
    description = rd.string("campaign", "description", sec.get("description", ""))
    scen = rd.string("campaign", "scenario",
                     rd.required("campaign", sec, "scenario", "a shipped name or a path"))
    scen_path = Path(scen)
    if not scen_path.is_absolute() and base_dir is not None:
        scen_path = Path(base_dir) / scen
    from flexteleop.scenarios import SCENARIO_KINDS

    try:  # a file beside the campaign first, else a shipped scenario by name
        sdata, ssource, sbase = read_scenario_file(scen_path if scen_path.exists() else scen)
        kind = scenario_kind(sdata, ssource, tuple(SCENARIO_KINDS))
    except ScenarioError as exc:
        raise rd.fail("campaign", "scenario", str(exc)) from None
    sbase_s = None if sbase is None else str(Path(sbase).resolve())

    runner = None
    if "runner" in sec:
        runner = rd.string("campaign", "runner", sec["runner"])
        mod, sep, fn = runner.partition(":")
        if not sep or not mod or not fn:
            raise rd.fail("campaign", "runner", f"must be 'module:function', got {runner!r}")
    options = rd.table("campaign.runner_options", sec.get("runner_options", {}), None)
    if options and runner is None:
        raise rd.fail("campaign", "runner_options", "only with a custom runner")
    options = rd.plain("campaign", "runner_options", options)

    raw_metrics = rd.required("campaign", sec, "metrics", "a list of metric names")
    if not isinstance(raw_metrics, list) or not raw_metrics:
        raise rd.fail("campaign", "metrics", "must be a non-empty list of metric names")
    metrics: list[str] = []
    for m in raw_metrics:
        m = rd.string("campaign", "metrics", m)
        if runner is None:
            if m not in METRICS:
                raise rd.fail("campaign", "metrics",
                              f"unknown metric {m!r} (known: {', '.join(METRICS)})")
            if kind not in METRICS[m].kinds:
                known = [k for k, v in METRICS.items() if kind in v.kinds]
                raise rd.fail("campaign", "metrics", f"{m!r} is not defined for {kind} "
                              f"scenarios (known: {', '.join(known)})")
        if m in metrics:
            raise rd.fail("campaign", "metrics", f"duplicate metric {m!r}")
        metrics.append(m)

    seeds = _seeds(rd, sec)
    seed_key: str | None = None
    if "seed_key" in sec:
        seed_key = rd.key_path("campaign", rd.string("campaign", "seed_key", sec["seed_key"]))

    fixed = rd.table("fixed", data.get("fixed", {}), None)
    fixed_items = [(rd.key_path("fixed", k), rd.plain("fixed", k, v)) for k, v in fixed.items()]
    try:
        base = apply_overrides(sdata, fixed_items)
    except ScenarioError as exc:
        raise rd.fail("fixed", None, str(exc)) from None
    _check_scenario(rd, "fixed", None, kind, base, ssource, sbase_s,
                    "the base scenario with these overrides is refused", runner is None)
    if "seed_key" not in sec and _takes(kind, apply_overrides(base, [(DEFAULT_SEED_KEY, 0)]),
                                        ssource, sbase_s):
        seed_key = DEFAULT_SEED_KEY

    axes_tab = rd.table("axes", data.get("axes", {}), None)
    grid_axes = tuple(rd.axis(k, v) for k, v in axes_tab.items())
    sample_axes = _sample(rd, data)
    seen = [a.key for a in grid_axes]
    for a in sample_axes:
        if a.key in seen:
            raise rd.fail("sample.axes", a.key, "is also a grid axis")
    if seed_key is not None and seed_key in seen + [a.key for a in sample_axes]:
        raise rd.fail("campaign", "seed_key", f"{seed_key} is also an axis")
    n_cases = _count(grid_axes, sample_axes, seeds)
    if n_cases > _MAX_CASES:  # counted from the axes' lengths, before any case is made
        raise rd.fail("axes", None, f"{n_cases} cases (more than {_MAX_CASES})")
    _check_values(rd, kind, base, grid_axes, sample_axes, ssource, sbase_s,
                  runner is None)
    if seed_key is not None and runner is None:
        trial = apply_overrides(base, [(seed_key, seeds[0])])
        _check_scenario(rd, "campaign", "seed_key", kind, trial, ssource, sbase_s,
                        f"{seed_key} does not take a seed")

    plot = _plot(rd, data, [a.key for a in grid_axes + sample_axes], metrics)
    return Campaign(name, description, kind, base, ssource, sbase_s, grid_axes, sample_axes,
                    seeds, seed_key, tuple(metrics), runner, dict(options), plot, source)


def _count(grid_axes: Sequence[Axis], sample_axes: Sequence[Axis], seeds: Sequence[int]
           ) -> int:
    """Cases of the expansion, from the axes' lengths (no case is made)."""
    n = math.prod(len(a.values) for a in grid_axes)
    if sample_axes:
        n *= len(sample_axes[0].values)
    return n * len(seeds)


def _check_values(rd: ScenarioReader, kind: str, base: Mapping[str, Any],
                  grid_axes: Sequence[Axis], sample_axes: Sequence[Axis], source: str,
                  base_dir: str | None, runs: bool) -> None:
    """Refuse at load what a case would refuse when it runs.

    Every combination of axis values is built, parsed and checked (the scenario's
    ``check()``: the rate, the output step, the run's size) when there are at most
    :data:`CHECK_ALL_LIMIT` of them; beyond that, each value of each axis with the first
    value of every other axis (a refused combination of values that are each accepted
    is then a failed row).
    """
    axes = (*grid_axes, *sample_axes)
    if not axes:
        return
    firsts = [(a.key, a.values[0]) for a in axes]
    if len(axes) > 1:  # (one axis: its first value is checked below, under its key)
        what = ", ".join(f"{k} = {v!r}" for k, v in firsts)
        _check_scenario(rd, "axes", None, kind, apply_overrides(base, firsts), source,
                        base_dir, f"the first case ({what}) is refused", runs)
    section = {a.key: "axes" if a in grid_axes else "sample.axes" for a in axes}
    # Each value alone first, so that a refused value is named with its own key.
    for j, a in enumerate(axes):
        for v in (a.values if a in grid_axes else a.values[:1]):
            items = [*firsts[:j], (a.key, v), *firsts[j + 1:]]
            try:
                trial = apply_overrides(base, items)
            except ScenarioError as exc:
                raise rd.fail(section[a.key], a.key, str(exc)) from None
            _check_scenario(rd, section[a.key], a.key, kind, trial, source, base_dir,
                            f"value {v!r} is refused", runs)
    if _count(grid_axes, sample_axes, (0,)) > CHECK_ALL_LIMIT:
        return
    keys = [a.key for a in axes]
    for combo in _combinations(grid_axes, sample_axes):
        trial = apply_overrides(base, list(zip(keys, combo, strict=True)))
        what = ", ".join(f"{k} = {v!r}" for k, v in zip(keys, combo, strict=True))
        _check_scenario(rd, "axes", None, kind, trial, source, base_dir,
                        f"the case {what} is refused", runs)


def _combinations(grid_axes: Sequence[Axis], sample_axes: Sequence[Axis]
                  ) -> Iterator[tuple[Any, ...]]:
    """Axis values of each case in expansion order (grid, last axis fastest, then the
    sample point), made one at a time."""
    points: Iterable[tuple[Any, ...]] = (
        list(zip(*(a.values for a in sample_axes), strict=True)) if sample_axes else [()])
    for g in itertools.product(*(a.values for a in grid_axes)):
        for p in points:
            yield (*g, *p)


def _plot(rd: _CampaignReader, data: Mapping[str, Any], axes: list[str],
          metrics: list[str]) -> PlotSpec:
    sec = rd.section("plot", _PLOT_KEYS)
    out: dict[str, Any] = {}
    if "metric" in sec:
        out["metric"] = rd.string("plot", "metric", sec["metric"], metrics)
    for k in ("x", "y"):
        if k in sec:
            out[k] = rd.string("plot", k, sec[k], axes)
    if "boundary" in sec:
        out["boundary"] = rd.string("plot", "boundary", sec["boundary"], BOUNDARIES)
    for k in ("log_x", "log_y"):
        if k in sec:
            out[k] = rd.boolean("plot", k, sec[k])
    return PlotSpec(**out)
