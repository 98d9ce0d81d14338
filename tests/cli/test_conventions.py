"""The conventions every `flexteleop` command follows (docs/conventions.md, "Options").

These tests walk the whole click command tree, so a command or option added later is
held to the same rules: unit suffixes spelt as SI writes them, old spellings still
parsed but hidden, errors that name the option the user typed, global options after
the subcommand, JSON listings, ``python -m flexteleop`` and ``--version``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator

import click
import pytest
from click.testing import CliRunner

import flexteleop
from flexteleop.cli._options import OPTION_UNIT_SUFFIXES, SpeltOption, unit_suffix
from flexteleop.cli.main import cli

#: Options that take no quantity with a unit: flags are exempt anyway; these take names,
#: paths, counts, dimensionless numbers, addresses, or SI values by name (--param).
#: Adding a name here is a decision: a quantity with a unit gets a suffix instead.
DIMENSIONLESS = {
    "--out", "--seed", "--controller", "--param", "--derivative", "--profile", "--n-sites",
    "--weber-fraction", "--n-omega", "--x", "--y", "--x-range", "--y-range", "--n",
    "--nodes", "--method", "--repeats", "--listen", "--connect", "--overrun-streak",
    "--cpu", "--rt-priority", "--metric", "--scheduler", "--workers", "--max-cases", "--jobs",
}

#: Arguments that make each leaf command valid and quick, so that one bad value is the
#: only thing wrong with the command line.
BASE_ARGS: dict[str, list[str]] = {
    "reproduce": ["--out", "{tmp}/r", "no-such-figure-is-reached"],
    "run": ["fig3", "--out", "{tmp}/o"],
    "stiffness": [],
    "analyze digital-stability": [],
    "analyze palpation": [],
    "analyze passivity": [],
    "analyze stability-map": [],
    "analyze transparency": [],
    "rod": ["--length-m", "0.1", "--stiffness-Nm2", "3e-4,3e-4,2.3e-4",
            "--tip-force-N", "0.05,0,0"],
    "ctr fk": ["--bending-stiffness-Nm2", "1.5e-4,1.5e-4", "--precurvature-per-m", "15,15",
               "--theta-rad", "1.0472,-1.0472", "--length-m", "0.0427"],
    "ctr ik": ["--bending-stiffness-Nm2", "1.5e-4,1.5e-4", "--precurvature-per-m", "15,15",
               "--tip-m", "0.0068,0,0.05"],
    "tubes ik": ["fig5", "--tip-m", "0.03,0.0,0.18"],
    "tubes solve": ["fig5", "--rotations-rad", "0,0,0", "--translations-m", "-0.1,-0.05,-0.05"],
    "bench": ["no-such-suite-is-reached"],
    "serve": ["fig3", "--listen", "127.0.0.1:0", "--rate-Hz", "1000", "--duration-s", "0.01"],
    "device sim": ["fig3", "--connect", "127.0.0.1:9", "--duration-s", "0.01"],
}


def _commands(cmd: click.Command, path: tuple[str, ...] = ()
              ) -> Iterator[tuple[tuple[str, ...], click.Command]]:
    yield path, cmd
    if isinstance(cmd, click.Group):
        ctx = click.Context(cmd)
        for name in cmd.list_commands(ctx):
            sub = cmd.get_command(ctx, name)
            assert sub is not None
            yield from _commands(sub, (*path, name))


COMMANDS = list(_commands(cli))
LEAVES = [(p, c) for p, c in COMMANDS if not isinstance(c, click.Group)]
OPTIONS = [(p, c, o) for p, c in COMMANDS for o in c.params if isinstance(o, click.Option)]


def _id(path: tuple[str, ...]) -> str:
    return " ".join(path) or "flexteleop"


# -- 1. one spelling for unit suffixes ---------------------------------------------------

@pytest.mark.parametrize(("path", "cmd", "opt"), OPTIONS,
                         ids=[f"{_id(p)} {o.opts[-1]}" for p, _, o in OPTIONS])
def test_every_option_spells_its_unit_as_si_does(path, cmd, opt):
    if opt.is_flag or opt.count:
        return
    for name in (n for n in opt.opts if n.startswith("--")):
        if name in DIMENSIONLESS:
            continue
        sfx = unit_suffix(name)
        assert sfx is not None, (f"{_id(path)} {name}: no unit suffix; add one "
                                 f"({', '.join(OPTION_UNIT_SUFFIXES)}) or, if it has no "
                                 "unit, list it in DIMENSIONLESS")
        assert sfx in OPTION_UNIT_SUFFIXES, f"{_id(path)} {name}: write the unit as SI does"


@pytest.mark.parametrize(("name", "suffix", "ok"), [
    ("--max-force-N", "-N", True), ("--max-force-n", "-n", False), ("--rate-Hz", "-Hz", True),
    ("--rate-hz", "-hz", False), ("--watchdog-ms", "-ms", True),
    ("--background-N-per-m", "-N-per-m", True), ("--omega-min-rad-s", "-rad-s", True),
    ("--tolerance-db", "-db", False), ("--out", None, False), ("--n", None, False),
    ("--n-sites", None, False),
])
def test_unit_suffix_tells_a_miss_spelt_unit_from_none(name, suffix, ok):
    assert unit_suffix(name) == suffix
    assert (suffix in OPTION_UNIT_SUFFIXES) is ok


SPELT = [(p, c, o) for p, c, o in OPTIONS if isinstance(o, SpeltOption) and o.aliases]


def test_the_old_spellings_of_the_issue_are_kept():
    aliases = {a for _, _, o in SPELT for a in o.aliases}
    assert {"--max-force-n", "--force-n", "--rate-hz", "--rates-hz", "--tolerance-db",
            "--length", "--tip-force", "--background"} <= aliases


@pytest.mark.parametrize(("path", "cmd", "opt"), SPELT,
                         ids=[f"{_id(p)} {o.opts[0]}" for p, _, o in SPELT])
def test_an_old_spelling_parses_as_the_new_one_and_is_hidden(path, cmd, opt):
    value = "1,2" if opt.type.name == "text" else "1"
    new = cmd.make_context(path[-1], [opt.opts[0], value], resilient_parsing=True)
    help_text = cmd.get_help(click.Context(cmd, info_name=path[-1]))
    assert opt.opts[0] in help_text
    for alias in opt.aliases:
        old = cmd.make_context(path[-1], [alias, value], resilient_parsing=True)
        assert old.params[opt.name] == new.params[opt.name] is not None
        assert not any(line.split()[:1] == [alias] or f" {alias} " in f" {line} "
                       for line in help_text.splitlines()), (alias, help_text)


def test_old_spellings_give_the_same_result():
    runner = CliRunner()
    old = runner.invoke(cli, ["rod", "--length", "0.1", "--stiffness", "3e-4,3e-4,2.3e-4",
                              "--precurvature", "0,10,0", "--tip-force", "0.05,0,0", "--json"])
    new = runner.invoke(cli, ["rod", "--length-m", "0.1", "--stiffness-Nm2",
                              "3e-4,3e-4,2.3e-4", "--precurvature-per-m", "0,10,0",
                              "--tip-force-N", "0.05,0,0", "--json"])
    assert old.exit_code == new.exit_code == 0, old.output + new.output
    a, b = json.loads(old.stdout), json.loads(new.stdout)
    assert a["tip_position_m"] == b["tip_position_m"]


# -- 2. errors name the option the user typed --------------------------------------------

def _error_line(args: list[str]) -> str:
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 1, (args, res.output)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


def test_every_leaf_command_has_base_arguments_here():
    assert {_id(p) for p, _ in LEAVES} - {"campaign run", "campaign plot", "tubes list"} \
        <= set(BASE_ARGS), "add the new command to BASE_ARGS"


NUMERIC = [(p, o) for p, c in LEAVES if _id(p) in BASE_ARGS for o in c.params
           if isinstance(o, click.Option) and not o.is_flag and o.type.name == "float"]


@pytest.mark.parametrize(("path", "opt"), NUMERIC,
                         ids=[f"{_id(p)} {o.opts[0]}" for p, o in NUMERIC])
def test_a_non_finite_value_is_refused_naming_the_option_typed(path, opt, tmp_path):
    base = [a.replace("{tmp}", str(tmp_path)) for a in BASE_ARGS[_id(path)]]
    base = [a for a in base if "no-such" not in a]
    # drop the base's own value for this option, if it sets one
    for i in range(len(base) - 1):
        if base[i] in opt.opts:
            del base[i:i + 2]
            break
    line = _error_line([*path, *base, opt.opts[0], "nan"])
    assert f"{opt.opts[0]} nan" in line or f"{opt.opts[0]}: " in line, line


@pytest.mark.parametrize(("args", "needle"), [
    (["serve", "fig3", "--watchdog-ms", "-1"], "--watchdog-ms -1: watchdog_s must be > 0"),
    (["serve", "fig3", "--max-force-N", "-2"], "--max-force-N -2: max_master_force_N"),
    (["serve", "fig3", "--max-force-n", "-2"], "--max-force-n -2: max_master_force_N"),
    (["stiffness", "--param", "kc1=-5"], "--param kc1=-5: must be > 0"),
    (["stiffness", "--rate-hz", "abc"], "'--rate-hz'"),
    (["stiffness", "--rate-Hz", "abc"], "'--rate-Hz'"),
    (["stiffness", "--rate-hz", "-1"], "--rate-hz: must be > 0"),
    (["stiffness", "--controller", "nope"], "--controller: unknown controller 'nope'"),
    (["stiffness", "--param", "kx=1"], "--param kx=1: unknown parameter 'kx'"),
    (["analyze", "palpation", "--background", "-1"], "--background -1: must be > 0"),
    (["tubes", "ik", "fig5", "--tip-m", "0,0,0.1", "--tol-m", "-1"], "--tol-m -1: tol must"),
])
def test_errors_name_the_option_and_value_typed(args, needle):
    assert needle in _error_line(args)


def test_a_value_from_the_scenario_file_is_not_blamed_on_an_option():
    # fig3 is continuous-time: serving it needs a rate; --rate-Hz was not typed, so the
    # message is the library's, not "--rate-Hz None: ..."
    res = CliRunner().invoke(cli, ["serve", "fig3", "--duration-s", "0.01",
                                   "--listen", "127.0.0.1:0"])
    line = res.stderr.strip().splitlines()[-1]
    assert res.exit_code == 1 and line.startswith("error: rate_hz: "), res.stderr


# -- 3. global options after the subcommand, JSON listings, -m, --version ----------------

@pytest.mark.parametrize(("path", "cmd"), LEAVES, ids=[_id(p) for p, _ in LEAVES])
@pytest.mark.parametrize("flag", ["--quiet", "-q"])
def test_quiet_is_accepted_after_every_subcommand(path, cmd, flag):
    ctx = cmd.make_context(path[-1], [flag], resilient_parsing=True, obj={})
    assert ctx.obj["quiet"] is True
    assert "quiet" not in ctx.params  # not passed to the command, not in provenance


def test_quiet_after_the_subcommand_silences_progress(tmp_path):
    runner = CliRunner()
    loud = runner.invoke(cli, ["run", "fig3", "--duration-s", "0.2", "--out", str(tmp_path / "a")])
    after = runner.invoke(cli, ["run", "fig3", "--duration-s", "0.2", "--out",
                                str(tmp_path / "b"), "--quiet"])
    before = runner.invoke(cli, ["-q", "run", "fig3", "--duration-s", "0.2", "--out",
                                 str(tmp_path / "c")])
    assert loud.exit_code == after.exit_code == before.exit_code == 0
    assert "wrote" in loud.stderr
    assert after.stderr == before.stderr == ""


def test_reproduce_list_honours_json():
    from flexteleop.figures import figure_names

    res = CliRunner().invoke(cli, ["reproduce", "--list", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [f["name"] for f in doc["figures"]] == figure_names()
    assert all(f["description"] for f in doc["figures"])


def test_bench_list_names_the_suites_with_and_without_json():
    from flexteleop.bench import bench_names

    runner = CliRunner()
    plain = runner.invoke(cli, ["bench", "--list"])
    doc = json.loads(runner.invoke(cli, ["bench", "--list", "--json"]).stdout)
    assert [s["name"] for s in doc["suites"]] == bench_names()
    for name in bench_names():
        assert name in plain.stdout
        assert name in runner.invoke(cli, ["bench", "--help"]).stdout


def test_python_dash_m_flexteleop_and_version():
    run = [sys.executable, "-m", "flexteleop"]
    v = subprocess.run([*run, "--version"], capture_output=True, text=True, check=False)
    assert v.returncode == 0 and v.stdout == f"flexteleop {flexteleop.__version__}\n"
    h = subprocess.run([*run, "--help"], capture_output=True, text=True, check=False)
    assert h.returncode == 0 and "Usage: flexteleop" in h.stdout
    bad = subprocess.run([*run, "no-such-command"], capture_output=True, text=True,
                         check=False)
    assert bad.returncode == 1 and bad.stderr.startswith("error: ")
