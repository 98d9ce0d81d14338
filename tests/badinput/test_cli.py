"""Bad input on the command line: every case exits 1 with one `error:` line that names the
parameter and what would be accepted, prints no traceback or NaN, and writes nothing."""

from __future__ import annotations

import pytest

from tests.badinput.conftest import check_refused, run_cli

FK = ["ctr", "fk", "--bending-stiffness", "1.5e-4,1.5e-4", "--precurvature", "15,15"]
IK = ["ctr", "ik", "--bending-stiffness", "1.5e-4,1.5e-4", "--precurvature", "15,15"]
ROD = ["rod", "--length", "0.1", "--stiffness", "3e-4,3e-4,2.3e-4"]
FORCE = ["--tip-force", "0.05,0,0"]
ST = ["stiffness"]
TR = ["analyze", "transparency"]
PA = ["analyze", "passivity"]
SM = ["analyze", "stability-map", "--n", "3", "--n-omega", "10"]
DS = ["analyze", "digital-stability", "--controller", "proposed"]
PL = ["analyze", "palpation", "--n-sites", "3"]

# (case id, arguments, words the error line must contain, takes --out)
CASES: list[tuple[str, list[str], tuple[str, ...], bool]] = [
    # unknown names
    ("controller-stiffness", [*ST, "--controller", "bogus"], ("controller", "known:"), False),
    ("controller-transparency", [*TR, "--controller", "bogus"], ("controller", "known:"), True),
    ("controller-palpation", [*PL, "--controller", "bogus"], ("controller", "known:"), True),
    ("controller-digital", ["analyze", "digital-stability", "--controller", "bogus"],
     ("controller", "known:"), True),
    ("figure", ["reproduce", "no-such-figure"], ("figure 'no-such-figure'", "known:"), True),
    ("scenario", ["run", "no-such-scenario"], ("cannot read scenario", "shipped scenarios:"),
     True),
    ("bench", ["bench", "--repeats", "1", "no-such-suite"], ("no-such-suite", "known:"), False),
    ("parameter-stiffness", [*ST, "--param", "zz=1"], ("parameter 'zz'", "known:"), False),
    ("parameter-transparency", [*TR, "--param", "zz=1"], ("parameter 'zz'", "known:"), True),
    ("map-axis", [*SM, "--x", "zz"], ("zz", "known:"), True),
    ("derivative-stiffness", [*ST, "--derivative", "bogus"], ("derivative", "exact"), False),
    ("derivative-analyze", [*TR, "--derivative", "bogus"], ("--derivative", "exact"), True),
    ("rod-method", [*ROD, *FORCE, "--method", "bogus"], ("--method", "exact"), False),
    ("profile", [*PL, "--profile", "bogus"], ("--profile", "gaussian"), True),
    # malformed NAME=VALUE and comma lists
    ("param-no-equals", [*ST, "--param", "kl"], ("--param", "NAME=VALUE"), False),
    ("param-no-name", [*ST, "--param", "=5"], ("--param", "NAME=VALUE"), False),
    ("param-not-number", [*ST, "--param", "kl=abc"], ("kl", "real number"), False),
    ("rates-list", [*DS, "--rates-hz", "1000,abc"], ("--rates-hz", "numbers"), True),
    ("rates-empty", [*DS, "--rates-hz", ""], ("--rates-hz", "numbers"), True),
    ("range-list", [*SM, "--x-range", "a,b"], ("--x-range", "comma-separated"), True),
    ("range-order", [*SM, "--x-range", "5,1"], ("--x-range", "low < high"), True),
    ("rod-force-length", [*ROD, "--tip-force", "1,2"], ("--tip-force", "3"), False),
    ("rod-stiffness-list", ["rod", "--length", "0.1", "--stiffness", "1,x,1", *FORCE],
     ("--stiffness", "comma-separated"), False),
    ("fk-theta-list", [*FK, "--theta", "1", "--length", "0.04"], ("--theta", "2"), False),
    ("ik-tip-list", [*IK, "--tip", "0,0"], ("--tip", "3"), False),
    ("ik-reference-list", [*IK, "--tip", "0.0068,0,0.05", "--reference", "1,2"],
     ("--reference", "3"), False),
    # non-finite and non-physical paper parameters
    *[(f"param-{n}-nan", [*ST, "--param", f"{n}=nan"], (n, "finite"), False)
      for n in ("m", "c", "m1", "c1", "m2", "c2", "kl", "kc1", "kc2", "kc3", "kc4", "ke")],
    *[(f"param-{n}-negative", [*ST, "--param", f"{n}=-1"], (n, ">"), False)
      for n in ("m", "c", "m1", "c1", "m2", "c2", "kl", "kc1", "kc2", "kc3", "kc4", "ke")],
    ("param-kl-tiny", [*ST, "--param", "kl=1e-300"], ("kl", "between"), False),
    ("param-m-huge", [*ST, "--param", "m=1e300"], ("m", "between"), False),
    ("param-ke-huge", [*ST, "--param", "ke=1e300"], ("ke", "between"), False),
    ("param-kc1-zero", [*ST, "--param", "kc1=0"], ("kc1", "> 0"), False),
    ("param-kl-inf-analyze", [*TR, "--param", "kl=inf"], ("kl", "finite"), True),
    ("param-be-negative", [*TR, "--param", "be=-1"], ("be", ">= 0"), True),
    # rates, delays, durations, forces, grids
    ("rate-zero", [*ST, "--rate-hz", "0"], ("rate", "> 0"), False),
    ("rate-negative", [*TR, "--rate-hz", "-5"], ("rate", "> 0"), True),
    ("rate-nan", [*ST, "--rate-hz", "nan"], ("--rate-hz", "finite"), False),
    ("rates-negative", [*DS, "--rates-hz", "-1000"], ("rate", "> 0"), True),
    ("delay-negative", [*ST, "--rate-hz", "1e4", "--delay-s", "-1"], ("--delay-s -1:", ">= 0"),
     False),
    ("delay-continuous", [*ST, "--delay-s", "0.001"], ("--delay-s 0.001: ", "rate_hz"), False),
    ("delay-fraction", [*ST, "--rate-hz", "1e4", "--delay-s", "0.00015"],
     ("--delay-s 0.00015: ", "whole number"), False),
    ("delay-digital-map", [*DS, "--delay-s", "-1"], ("delay", ">= 0"), True),
    ("force-nan", [*ST, "--force-n", "nan"], ("force", "finite"), False),
    ("force-zero", [*ST, "--force-n", "0"], ("force", "non-zero"), False),
    ("duration-zero", ["run", "fig3", "--duration-s", "0"], ("--duration-s", "> 0"), True),
    ("duration-nan", ["run", "fig3", "--duration-s", "nan"], ("--duration-s", "finite"), True),
    ("duration-oversize-1dof", ["run", "fig3", "--duration-s", "1e9"],
     ("duration_s", "limit"), True),
    ("duration-oversize-ctr", ["run", "fig11", "--duration-s", "1e9"], ("duration", "limit"),
     True),
    ("rate-oversize", [*ST, "--rate-hz", "1e9"], ("--rate-hz 1e+09: ", "accurate up to"), False),
    ("omega-negative", [*TR, "--omega-min", "-1"], ("omega", "> 0"), True),
    ("omega-order", [*PA, "--omega-min", "10", "--omega-max", "1"], ("omega", "exceed"), True),
    ("n-omega-zero", [*TR, "--n-omega", "0"], ("--n-omega 0: ", ">="), True),
    ("n-omega-oversize", [*TR, "--n-omega", "10000000000"], ("--n-omega 10000000000:", "limit"),
     True),
    ("tolerance-negative", [*TR, "--tolerance-db", "-3"], ("tolerance", "> 0"), True),
    ("tau-zero", [*TR, "--derivative", "filtered", "--tau-d-s", "0"], ("--tau-d-s 0:", "> 0"),
     True),
    ("map-n-one", [*SM, "--n", "1"], ("--n", ">= 2"), True),
    ("map-n-oversize", [*SM, "--n", "100000"], ("grid", "limit"), True),
    ("palp-background", [*PL, "--background", "-1"], ("background", "> 0"), True),
    ("palp-inclusion-nan", [*PL, "--inclusion", "nan"], ("inclusion", "finite"), True),
    ("palp-radius", [*PL, "--radius", "0"], ("radius", "> 0"), True),
    ("palp-sites", [*PL, "--n-sites", "0"], ("--n-sites", ">= 1"), True),
    ("palp-weber", [*PL, "--weber-fraction", "-0.1"], ("weber", "> 0"), True),
    # seeds and gains of the bench
    ("seed-negative", ["reproduce", "--seed", "-1", "fig3"], ("--seed", "[0, 4294967295]"), True),
    ("seed-huge", ["reproduce", "--seed", str(2**40), "fig3"], ("--seed", "[0, 4294967295]"),
     True),
    ("bench-repeats", ["bench", "--repeats", "0"], ("--repeats", "1"), False),
    # rod
    ("rod-length-negative", ["rod", "--length", "-1", "--stiffness", "1,1,1", *FORCE],
     ("--length", "> 0"), False),
    ("rod-length-nan", ["rod", "--length", "nan", "--stiffness", "1,1,1", *FORCE],
     ("--length", "finite"), False),
    ("rod-stiffness-zero", ["rod", "--length", "1", "--stiffness", "1,0,1", *FORCE],
     ("--stiffness", "> 0"), False),
    ("rod-force-nan", [*ROD, "--tip-force", "nan,0,0"], ("--tip-force", "finite"), False),
    ("rod-nodes-one", [*ROD, *FORCE, "--nodes", "1"], ("--nodes", "between 2 and"), False),
    ("rod-nodes-oversize", [*ROD, *FORCE, "--nodes", "10000000000"],
     ("nodes", "between 2 and 1000000"), False),
    # CTR kinematics: out-of-range joints, non-physical tubes, unreachable targets
    ("fk-stiffness-zero", ["ctr", "fk", "--bending-stiffness", "0,1.5e-4", "--precurvature",
                           "15,15", "--theta", "0,0", "--length", "0.04"],
     ("--bending-stiffness", "> 0"), False),
    ("fk-precurvature-negative", ["ctr", "fk", "--bending-stiffness", "1.5e-4,1.5e-4",
                                  "--precurvature", "-1,15", "--theta", "0,0", "--length",
                                  "0.04"], ("--precurvature", ">= 0"), False),
    ("fk-length-negative", [*FK, "--theta", "0,0", "--length", "-0.01"], ("--length", ">= 0"),
     False),
    ("fk-length-beyond-tube", [*FK, "--theta", "0,0", "--length", "0.2", "--tube-length",
                               "0.1"], ("length", "0.1"), False),
    ("fk-theta-nan", [*FK, "--theta", "nan,0", "--length", "0.04"], ("--theta", "finite"),
     False),
    ("fk-nodes-one", [*FK, "--theta", "0,0", "--length", "0.04", "--nodes", "1"],
     ("--nodes", ">= 2"), False),
    ("fk-nodes-oversize", [*FK, "--theta", "0,0", "--length", "0.04", "--nodes",
                           "10000000000"], ("nodes", "limit"), False),
    ("ik-unreachable", [*IK, "--tip", "1,1,1", "--length-max", "0.1"],
     ("--tip", "--nearest"), False),
    ("ik-limits-order", [*IK, "--tip", "0.0068,0,0.05", "--length-max", "0.01",
                         "--length-min", "0.05"], ("--length-max", ">="), False),
    ("ik-tip-nan", [*IK, "--tip", "nan,0,0.05"], ("--tip", "finite"), False),
]


@pytest.mark.parametrize(("args", "needles", "takes_out"),
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_cli_refuses(args, needles, takes_out, out):
    res = run_cli(args, out if takes_out else None)
    check_refused(res, needles, out if takes_out else None)


@pytest.mark.parametrize("kind", ["file", "under-file", "proc"])
@pytest.mark.parametrize("command", [
    ["run", "fig3", "--duration-s", "0.2"], ["reproduce", "passivity"],
    ["analyze", "transparency"], ["analyze", "palpation", "--n-sites", "2"]])
def test_cli_refuses_unusable_output_folders(command, kind, tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    target = {"file": f, "under-file": f / "sub", "proc": "/proc/flexteleop"}[kind]
    res = run_cli([*command, "--out", str(target)])
    check_refused(res, ("--out", "folder"), None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize("kind", ["under-file", "proc"])  # a file: click refuses it
@pytest.mark.parametrize("command", [
    ["campaign", "digital-1dof", "--max-cases", "1", "--workers", "1"],
    ["serve", "teleop_1khz", "--listen", "127.0.0.1:0", "--duration-s", "0.01"]])
def test_campaign_and_serve_check_the_output_folder_first(command, kind, tmp_path):
    # they used to fail after the work (serve: after the whole run) with an OSError
    # that did not name --out
    f = tmp_path / "a-file"
    f.write_text("x")
    target = {"under-file": f / "sub", "proc": "/proc/flexteleop"}[kind]
    res = run_cli([*command, "--out", str(target)])
    check_refused(res, ("--out", "folder"), None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize("kind", ["under-file", "proc"])
def test_device_sim_checks_the_log_folder_first(kind, tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    target = {"under-file": f / "log.csv", "proc": "/proc/flexteleop/log.csv"}[kind]
    res = run_cli(["device", "sim", "teleop_1khz", "--connect", "127.0.0.1:5",
                   "--duration-s", "0.01", "--out", str(target)])
    check_refused(res, ("--out", "folder"), None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]
