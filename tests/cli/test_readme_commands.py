"""Every `flexteleop` command shown in README.md runs (shortened where it would be slow).

The commands are parsed out of the README's code blocks, so the README cannot drift
from the CLI: a renamed option or a failing example fails this test.
"""

import json
import re
import shlex
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"


def readme_commands() -> list[str]:
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```(?:sh|bash|console)?\n(.*?)```", text, flags=re.S)
    cmds = []
    for block in blocks:
        for line in block.splitlines():
            line = line.split("  #", 1)[0].strip()
            if line.startswith("flexteleop "):
                cmds.append(line)
    inline = re.findall(r"`(flexteleop [^`]+)`", text)
    # Prose that only names a command (`flexteleop serve`) is not a command to run.
    inline = [c for c in inline
              if any(tok.startswith("-") for tok in c.split()) or len(c.split()) > 3]
    return cmds + [c for c in inline if c not in cmds]


def _set_option(args: list[str], name: str, value: str) -> list[str]:
    if name in args:
        args[args.index(name) + 1] = value
        return args
    return [*args, name, value]


def shorten(args: list[str]) -> list[str]:
    """Make a README command quick, without changing what it exercises."""
    sub = args[0]
    if sub == "run":
        args = _set_option(args, "--duration-s", "0.2")
    elif sub == "reproduce" and "--list" not in args:
        # Figures are tested in tests/figures; here the command line is: run the
        # quickest figure with the README's other options.
        args = [a for a in args if a not in ("fig3", "passivity", "DIR")]
        args = [*args, "passivity"]
    elif sub == "analyze" and args[1] == "stability-map":
        args = _set_option(args, "--n", "3")
        args = _set_option(args, "--n-omega", "20")
    elif sub == "analyze" and args[1] == "palpation":
        args = _set_option(args, "--n-sites", "3")
    elif sub == "analyze" and args[1] == "digital-stability":
        args = [*args, "--controller", "proposed"]  # one controller of the three
    elif sub in ("serve", "device"):
        # a few ticks with no peer: the server stays DISABLED, the device sends into the void
        args = _set_option(args, "--duration-s", "0.3")
    elif sub == "bench":
        args = [*args, "--repeats", "1", "rod-ctr"]
    return args


COMMANDS = readme_commands()


def test_the_readme_shows_commands():
    assert len(COMMANDS) >= 12
    assert {c.split()[1] for c in COMMANDS} >= {"stiffness", "run", "analyze", "rod", "ctr",
                                                 "bench", "reproduce"}


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_runs(command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = ROOT / "src" / "flexteleop" / "scenarios" / "fig3.toml"
    shutil.copy(shipped, tmp_path / "my_scenario.toml")
    args = shlex.split(command)[1:]
    args = ["out" if a in ("out/", "DIR") else a for a in args]
    args = shorten(args)
    res = CliRunner().invoke(cli, ["-q", *args])
    assert res.exit_code == 0, f"{command!r} -> {args}: {res.output}"
    assert "Traceback" not in res.output
    if "--json" in args:
        json.loads(res.stdout)
    if (tmp_path / "out").exists():
        assert not list((tmp_path / "out").glob(".*.tmp"))
