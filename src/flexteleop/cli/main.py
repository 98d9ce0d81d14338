"""Entry point of the ``flexteleop`` command.

Subcommands live in their own modules and are imported only when called, so that
``flexteleop --help`` does not pay for numba or matplotlib.

Every failure ends the same way (README, "Using it"): one line ``error: ...`` on stderr
and an exit status of

* 1 for every error: a bad value, an unknown name, a usage error (unknown option,
  missing argument, a value click cannot convert), a simulation that diverged, a file
  that cannot be written;
* 130 when interrupted by SIGINT (Ctrl-C), 143 when terminated by SIGTERM. Both unwind
  normally, so temporary files are removed and no half-written output is left.

Set ``FLEXTELEOP_TRACEBACK=1`` to see the Python traceback of an unexpected error.

Conventions every subcommand gets from here, not from its own module (docs/conventions.md,
"Options"):

* an error about a value the user typed names the option as typed and its value
  (``--watchdog-ms -1: watchdog_s must be > 0, got -0.001``), whatever name the library
  gave it (:func:`_typed_option`);
* the global options (``--quiet``) are accepted before or after the subcommand;
* ``--version`` prints ``flexteleop <version>``; ``python -m flexteleop`` is this command.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import click
from click.core import ParameterSource

from flexteleop.cli._options import TYPED_ARGS, typed_spelling
from flexteleop.errors import FlexTeleopError, ParameterError, UnknownNameError

__all__ = ["EXIT_ERROR", "EXIT_SIGINT", "EXIT_SIGTERM", "cli", "main"]

#: Exit status of every error (usage errors included).
EXIT_ERROR = 1
#: Exit status after SIGINT (128 + 2) and SIGTERM (128 + 15), the shell's convention.
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

# name -> (module, attribute, one-line help). Keep in sync with README's CLI table.
_COMMANDS: dict[str, tuple[str, str, str]] = {
    "reproduce": ("flexteleop.cli.reproduce", "reproduce", "Reproduce the paper's figures."),
    "run": ("flexteleop.cli.run", "run", "Run a TOML scenario file."),
    "stiffness": ("flexteleop.cli.stiffness", "stiffness", "Transmitted stiffness (1-DOF)."),
    "analyze": ("flexteleop.cli.analyze", "analyze", "Frequency-domain and stability analysis."),
    "rod": ("flexteleop.cli.rod", "rod", "Static Cosserat rod under a tip load."),
    "ctr": ("flexteleop.cli.ctr", "ctr", "Concentric tube robot kinematics."),
    "tubes": ("flexteleop.cli.tubes", "tubes", "N-tube concentric tube robot with torsion."),
    "bench": ("flexteleop.cli.bench", "bench", "Benchmarks against reference solvers."),
    "serve": ("flexteleop.cli.serve", "serve", "Serve a scenario to a master device (UDP)."),
    "device": ("flexteleop.cli.device", "device", "Master devices: the simulated one."),
    "campaign": ("flexteleop.cli.campaign", "campaign", "Parameter campaigns on Dask."),
}


# click >= 8.2 raises this (a UsageError) for a group called without a subcommand.
_NoArgsIsHelp: type[click.UsageError] = getattr(
    click.exceptions, "NoArgsIsHelpError", type("_NeverRaised", (click.UsageError,), {}))


class _Terminated(KeyboardInterrupt):
    """Raised in the main thread when SIGTERM arrives: unwinds like Ctrl-C."""


class _Interrupted(Exception):
    """A KeyboardInterrupt that has unwound the command (click would print a blank line)."""

    def __init__(self, terminated: bool) -> None:
        super().__init__("terminated" if terminated else "interrupted")
        self.terminated = terminated


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into an exception for the duration, so ``finally`` blocks run."""
    def handler(signum: int, frame: object) -> None:
        raise _Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave the default disposition
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _error(message: str, status: int = EXIT_ERROR) -> int:
    click.echo(f"error: {_one_line(message)}", err=True)
    return status


def _run_reporting_errors(call: Callable[[], Any]) -> int:
    """Call ``call``; turn every way it can fail into one ``error:`` line and a status."""
    try:
        rv = call()
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except _NoArgsIsHelp as exc:  # a bare group (`flexteleop`, `flexteleop analyze`): its help
        if exc.ctx is not None:
            click.echo(exc.ctx.get_help())
        return 0
    except click.UsageError as exc:
        hint = ""
        if exc.ctx is not None:
            hint = f" (see '{exc.ctx.command_path} --help')"
        return _error(exc.format_message() + hint)
    except click.ClickException as exc:
        return _error(exc.format_message())
    except (_Interrupted, click.exceptions.Abort, KeyboardInterrupt) as exc:
        cause = exc.__cause__ or exc.__context__
        if (isinstance(exc, _Interrupted) and exc.terminated) or isinstance(
                exc, _Terminated) or isinstance(cause, _Terminated):
            return _error("terminated (SIGTERM); no partial output was written", EXIT_SIGTERM)
        return _error("interrupted; no partial output was written", EXIT_SIGINT)
    except FlexTeleopError as exc:
        return _error(str(exc))
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        return _error(f"{where}{exc.strerror or exc}")
    except Exception as exc:
        if os.environ.get("FLEXTELEOP_TRACEBACK"):
            raise
        return _error(f"internal error ({type(exc).__name__}: {exc}); please report it, "
                      "with FLEXTELEOP_TRACEBACK=1 for the traceback")
    return rv if isinstance(rv, int) else 0


# Unit suffixes of library names (flexteleop.files.UNIT_SUFFIXES, plus ms), lower case, so
# that a library's ``watchdog_s`` is found as the option ``--watchdog-ms``. Written out
# here: importing flexteleop.files would slow ``flexteleop --help``.
_NAME_UNITS = ("_n_per_m", "_ns_per_m", "_rad_per_m", "_per_m", "_m_s2", "_m_s", "_rad_s",
               "_rad_m", "_nm2", "_nm", "_rad", "_deg", "_hz", "_db", "_kg", "_ms", "_s",
               "_m", "_n")


def _base_name(name: str) -> str:
    low = name.lower().lstrip("-").replace("-", "_")
    for sfx in _NAME_UNITS:
        if low.endswith(sfx) and len(low) > len(sfx):
            return low[: -len(sfx)]
    return low


def _typed(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple | list):
        return ",".join(_typed(v) for v in value)
    return str(value)


def _typed_options(ctx: click.Context) -> Iterator[tuple[click.Option, str, Any]]:
    """The options the user typed in ``ctx`` and its parents: (option, spelling, value)."""
    c: click.Context | None = ctx
    while c is not None:
        for p in c.command.params:
            if (isinstance(p, click.Option) and p.name is not None and p.name in c.params
                    and c.get_parameter_source(p.name) is ParameterSource.COMMANDLINE):
                yield p, typed_spelling(p), c.params[p.name]
        c = c.parent


def _typed_option(ctx: click.Context, exc: ParameterError | UnknownNameError) -> str | None:
    """The message of ``exc`` led by the option the user typed for it, or None if none.

    A :class:`ParameterError` is matched by its parameter name: the option's own name
    (``rate_hz`` is ``--rate-Hz``), one of a :class:`~flexteleop.cli._options.SpeltOption`'s
    ``library_names``, a ``NAME=VALUE`` item of a repeatable option (``--param kc1=-5``),
    and last, if only one option fits, the same name under another unit (``watchdog_s``
    is ``--watchdog-ms``). An :class:`UnknownNameError` is matched by the unknown value.
    Only options given on the command line count, so a value read from a scenario file
    keeps the message that names its key.
    """
    typed = list(_typed_options(ctx))
    text = str(exc)
    if isinstance(exc, UnknownNameError):
        for _, spelling, value in typed:
            if value == exc.name or (isinstance(value, tuple) and exc.name in value):
                return f"{spelling}: {text}"
            for item in value if isinstance(value, tuple) else ():  # --param kx=1
                if isinstance(item, str) and item.partition("=")[0].strip() == exc.name:
                    return f"{spelling} {item}: {text}"
        return None
    name = exc.name
    rest = text.removeprefix(f"{name}: ")
    if name.startswith("-"):  # already an option's name: the user may have typed an alias
        for p, spelling, _ in typed:
            if name in p.opts and spelling != name:
                return f"{spelling}: {rest}"
        return None
    for p, spelling, value in typed:
        if p.multiple and isinstance(value, tuple):
            for item in value:
                if isinstance(item, str) and item.partition("=")[0].strip() == name:
                    return f"{spelling} {item}: {rest}"
        elif name.lower() == (p.name or "").lower():
            return f"{spelling} {_typed(value)}: {rest}"
        elif name in getattr(p, "library_names", ()):
            return f"{spelling} {_typed(value)}: {name} {rest}"
    same_base = [(s, v) for p, s, v in typed if not p.multiple
                 and _base_name(p.name or "") == _base_name(name)]
    if len(same_base) == 1:
        spelling, value = same_base[0]
        return f"{spelling} {_typed(value)}: {name} {rest}"
    return None


class _Context(click.Context):
    """The context of every flexteleop command: errors name the option the user typed."""

    def invoke(self, callback: Any, /, *args: Any, **kwargs: Any) -> Any:
        try:
            return super().invoke(callback, *args, **kwargs)
        except (ParameterError, UnknownNameError) as exc:
            message = _typed_option(self, exc)
            if message is not None:
                exc.args = (message,)  # same exception, its type and attributes kept
            raise


def _set_quiet(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if value:
        ctx.ensure_object(dict)
        ctx.obj["quiet"] = True


def _quiet_option() -> click.Option:
    return click.Option(["--quiet", "-q"], is_flag=True, expose_value=False, is_eager=True,
                        callback=_set_quiet, help="No progress bars.")


def _adopt(cmd: click.Command) -> click.Command:
    """Give ``cmd`` and its subcommands the conventions of the module docstring: the
    context that names typed options in errors, and the global options after the
    subcommand. Idempotent."""
    cmd.context_class = _Context
    if not any(p.name == "quiet" for p in cmd.params):
        cmd.params.append(_quiet_option())
    if isinstance(cmd, click.Group):
        for sub in cmd.commands.values():
            _adopt(sub)
    return cmd


def _print_version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("flexteleop")
    except PackageNotFoundError:  # run from a source tree that was never installed
        from flexteleop import __version__ as v
    click.echo(f"flexteleop {v}")
    ctx.exit(0)


class _LazyGroup(click.Group):
    context_class = _Context

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(_COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS:
            return None
        module, attr, _ = _COMMANDS[cmd_name]
        cmd = getattr(importlib.import_module(module), attr)
        if not isinstance(cmd, click.Command):  # pragma: no cover - programming error
            raise TypeError(f"{module}.{attr} is not a click command")
        return _adopt(cmd)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Help from the table: listing commands must not import them all.
        with formatter.section("Commands"):
            formatter.write_dl([(name, h) for name, (_, _, h) in _COMMANDS.items()])

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Interrupted(isinstance(exc, _Terminated)) from None

    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        """click's ``main``, but every error is one ``error:`` line (module docstring).

        The program name is always ``flexteleop`` (``CliRunner`` would pass ``cli``).
        """
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        TYPED_ARGS.set(tuple(sys.argv[1:] if args is None else args))
        with _sigterm_as_interrupt():
            status = _run_reporting_errors(
                lambda: super(_LazyGroup, self).main(
                    args, "flexteleop", complete_var, False, **extra))
        sys.exit(status)


@click.group(cls=_LazyGroup)
@click.option("--quiet", "-q", is_flag=True,
              help="No progress bars (also accepted after the subcommand).")
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=_print_version, help="Print 'flexteleop <version>' and exit.")
@click.pass_context
def cli(ctx: click.Context, quiet: bool) -> None:
    """Simulate, analyse and run force-feedback teleoperation of flexible surgical robots.

    All quantities are SI (m, N, s, rad) unless a flag's name says otherwise. Errors print
    one line 'error: ...' on stderr and exit with status 1 (130 after Ctrl-C, 143 after
    SIGTERM).
    """
    ctx.ensure_object(dict)
    ctx.obj["quiet"] = quiet or bool(ctx.obj.get("quiet"))


def main(argv: list[str] | None = None) -> None:
    """Run the CLI. Returns on success; on any error prints ``error: ...`` and raises
    ``SystemExit`` with the status of the module docstring."""
    TYPED_ARGS.set(tuple(sys.argv[1:] if argv is None else argv))
    with _sigterm_as_interrupt():
        status = _run_reporting_errors(
            lambda: cli.main(args=argv, prog_name="flexteleop", standalone_mode=False))
    if status:
        sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    main()
