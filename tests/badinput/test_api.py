"""Bad input to the Python API: each case raises a flexteleop error of the stated type whose
message names the parameter and what would be accepted, and leaves no file behind."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexteleop as ft
from flexteleop.errors import (
    FlexTeleopError,
    ParameterError,
    UnknownNameError,
    UnreachableTargetError,
)

P = ft.TeleoperatorParams.paper()
ENV = ft.LinearSpring(500.0)
OP = ft.Sinusoid(2.0, 0.5)


def _spec(**kw):
    return ft.LoopSpec.from_options(P, environment=ENV, **kw)


def _sim(duration_s=0.1, output_dt_s=None, **kw):
    return ft.simulate_1dof(_spec(**kw), OP, duration_s=duration_s, output_dt_s=output_dt_s)


def _pair():
    return ft.TubePair.paper_sec4e()


def _rod(**kw):
    args = {"length": 0.1, "stiffness": [3e-4, 3e-4, 2.3e-4], "precurvature": [0, 0, 0],
            "n_nodes": 20, **kw}
    return ft.Rod(args.pop("length"), args.pop("stiffness"), args.pop("precurvature"),
                  args.pop("n_nodes"))


def _ctr_run(**kw):
    sc = ft.load_scenario("fig11", kind="ctr")
    return sc.with_duration(kw.get("duration", 0.01)).run()


# (case id, call, exception type, words the message must contain)
CASES = [
    # unknown names
    ("controller", lambda: _sim(controller="bogus"), UnknownNameError, ("bogus", "known:")),
    ("derivative", lambda: _sim(derivative="bogus"), UnknownNameError, ("derivative", "exact")),
    ("override-name", lambda: P.with_overrides({"zz": 1.0}), UnknownNameError,
     ("zz", "known:")),
    ("figure", lambda: ft.figures.get_figure("nope") if hasattr(ft, "figures") else
     __import__("flexteleop.figures", fromlist=["get_figure"]).get_figure("nope"),
     UnknownNameError, ("figure 'nope'", "known:")),
    ("scenario", lambda: ft.load_scenario("no-such-scenario"), FlexTeleopError,
     ("cannot read scenario", "shipped scenarios")),
    ("bench", lambda: __import__("flexteleop.bench", fromlist=["run_benchmarks"])
     .run_benchmarks(["nope"], repeats=1), UnknownNameError, ("nope", "known:")),
    ("transparency-controller", lambda: ft.transparency(_spec(controller="bogus")),
     UnknownNameError, ("bogus", "known:")),
    # paper parameters: non-finite, non-physical
    *[(f"{n}-nan", (lambda n=n: P.with_overrides({n: math.nan})), ParameterError,
       (n, "finite")) for n in ("m", "c", "m1", "c1", "m2", "c2", "kl", "kc1", "kc2", "kc3",
                                "kc4")],
    *[(f"{n}-range", (lambda n=n: P.with_overrides({n: 1e12})), ParameterError,
       (n, "between")) for n in ("m", "kl", "kc1", "kc3")],
    ("ke-negative", lambda: ft.LinearSpring(-1.0), ParameterError, ("ke", "> 0")),
    ("ke-huge", lambda: ft.LinearSpring(1e300), ParameterError, ("ke", "between")),
    ("be-negative", lambda: ft.KelvinVoigt(500.0, -1.0), ParameterError, ("be", ">= 0")),
    # rates, delays, durations
    ("duration-nan", lambda: _sim(duration_s=math.nan), ParameterError,
     ("duration_s", "finite")),
    ("duration-zero", lambda: _sim(duration_s=0.0), ParameterError, ("duration_s", "> 0")),
    ("duration-oversize", lambda: _sim(duration_s=1e9), ParameterError,
     ("duration_s", "limit")),
    ("rate-negative", lambda: _sim(rate_hz=-1.0), ParameterError, ("rate_hz", "> 0")),
    ("rate-oversize", lambda: _sim(rate_hz=1e9, duration_s=100.0), ParameterError,
     ("rate_hz", "accurate up to")),
    ("rate-duration-oversize", lambda: _sim(rate_hz=1e5, duration_s=1e6), ParameterError,
     ("duration_s", "limit")),
    ("delay-continuous", lambda: _sim(delay_s=1e-3), ParameterError, ("delay_s", "rate_hz")),
    ("delay-fraction", lambda: _sim(rate_hz=1e4, delay_s=1.5e-4), ParameterError,
     ("delay_s", "whole number")),
    ("measured-rate-inf", lambda: ft.measured_stiffness(_spec(rate_hz=math.inf)), ParameterError,
     ("rate_hz", "finite")),
    ("transparency-rate-negative", lambda: ft.transparency(_spec(rate_hz=-1.0)), ParameterError,
     ("rate_hz", "> 0")),
    ("output-dt", lambda: _sim(output_dt_s=-1.0), ParameterError, ("output_dt_s", "> 0")),
    ("measured-force-zero", lambda: ft.measured_stiffness(_spec(), force_N=0.0), ParameterError,
     ("force_N", "non-zero")),
    ("ctr-duration-oversize", lambda: _ctr_run(duration=1e9), ParameterError,
     ("duration", "limit")),
    # seeds
    ("seed-negative", lambda: __import__("flexteleop.figures", fromlist=["FigureConfig"])
     .FigureConfig(seed=-1), ParameterError, ("seed", "[0, 4294967295]")),
    ("seed-float", lambda: __import__("flexteleop.figures", fromlist=["FigureConfig"])
     .FigureConfig(seed=1.5), ParameterError, ("seed", "integer")),
    ("sensor-seed", lambda: ft.BackboneShapeSensor(21, seed=-1), ParameterError,
     ("seed", "[0, 4294967295]")),
    # rod
    ("rod-length", lambda: _rod(length=-1.0), ParameterError, ("length", "> 0")),
    ("rod-stiffness", lambda: _rod(stiffness=[1, 0, 1]), ParameterError, ("stiffness", "> 0")),
    ("rod-nodes", lambda: _rod(n_nodes=1), ParameterError, ("n_nodes", "between 2 and")),
    ("rod-nodes-oversize", lambda: _rod(n_nodes=10**10), ParameterError,
     ("n_nodes", "between 2 and 1000000")),
    ("rod-force-shape", lambda: ft.solve_rod(_rod(), [1.0, 2.0]), ParameterError,
     ("tip_force", "shape")),
    ("rod-force-nan", lambda: ft.solve_rod(_rod(), [math.nan, 0, 0]), ParameterError,
     ("tip_force", "finite")),
    # CTR kinematics: out-of-range joints, unreachable targets
    ("fk-joints-shape", lambda: ft.forward_kinematics(_pair(), [0.0, 0.0]), ParameterError,
     ("joints", "shape")),
    ("fk-length-negative", lambda: ft.forward_kinematics(_pair(), [0.0, 0.0, -0.01]),
     ParameterError, ("joints", ">= 0")),
    ("fk-beyond-limits", lambda: ft.forward_kinematics(_pair(), [0.0, 0.0, 5.0],
                                                       check_limits=True),
     ParameterError, ("joints", "outside")),
    ("backbone-nodes-oversize", lambda: ft.backbone(_pair(), [0.0, 0.0, 0.04], n_nodes=10**10),
     ParameterError, ("n_nodes", "limit")),
    ("ik-unreachable", lambda: ft.inverse_kinematics(_pair(), [1.0, 1.0, 1.0]),
     UnreachableTargetError, ("length_max",)),
    ("ik-nan", lambda: ft.inverse_kinematics(_pair(), [math.nan, 0.0, 0.05]), ParameterError,
     ("tip", "finite")),
    # grids
    ("omega-grid-oversize", lambda: __import__("flexteleop.onedof.analysis.passivity",
                                               fromlist=["frequency_grid"])
     .frequency_grid(1.0, 10.0, 10**10), ParameterError, ("n_omega", "limit")),
    ("map-oversize", lambda: ft.stability_map(_spec(), ("kc3", np.ones(10**5) * 300),
                                              ("kc4", np.ones(10**5) * 300)),
     ParameterError, ("grid", "limit")),
]


@pytest.mark.parametrize(("call", "exc_type", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_api_refuses(call, exc_type, needles, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(exc_type) as info:
        call()
    assert isinstance(info.value, FlexTeleopError)
    message = str(info.value)
    for needle in needles:
        assert needle in message, message
    assert list(tmp_path.iterdir()) == []
