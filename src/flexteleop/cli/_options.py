"""Command-line options that several commands share, and the one way options are spelt.

**Unit suffixes** (docs/conventions.md, "Options"): an option that takes a quantity with
a unit ends with the unit's SI symbol, case included, exactly as the data columns spell
it (:data:`flexteleop.files.UNIT_SUFFIXES` with ``-`` for ``_``): ``--duration-s``,
``--watchdog-ms``, ``--tip-m``, ``--max-force-N``, ``--tip-moment-Nm``,
``--background-N-per-m``, ``--rate-Hz``, ``--tolerance-dB``. Old spellings stay accepted
as hidden aliases (:class:`SpeltOption`); ``tests/cli/test_conventions.py`` walks every
command and fails on an option that breaks the rule.

Each factory returns a ``click.option`` decorator; the help text is an argument where the
commands word it for their own context.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextvars import ContextVar
from pathlib import Path
from typing import Any, TypeVar

import click

__all__ = [
    "OPTION_UNIT_SUFFIXES",
    "TYPED_ARGS",
    "SpeltOption",
    "delay_option",
    "json_option",
    "option",
    "plot_out_option",
    "rate_option",
    "typed_spelling",
    "unit_suffix",
]

F = TypeVar("F", bound=Callable[..., Any])

#: Unit suffixes an option name may end with, longest first: the data-column suffixes
#: (files.tables.UNIT_SUFFIXES, without the dimensionless ``_1`` and ``_bool``), plus
#: ``ms`` (a time typed in milliseconds) and ``rad-m`` (a joint vector of rotations then
#: translations, like ``joints_rad_m``).
OPTION_UNIT_SUFFIXES: tuple[str, ...] = tuple(sorted(
    {"-s", "-ms", "-m", "-m-s", "-m-s2", "-N", "-Nm", "-N-per-m", "-Ns-per-m", "-Nm2",
     "-rad", "-rad-s", "-rad-per-m", "-rad-m", "-per-m", "-Hz", "-dB", "-deg", "-kg"},
    key=len, reverse=True))


def unit_suffix(opt: str) -> str | None:
    """The unit suffix an option name ends with, spelt as written (``"-N"``), or None.

    A suffix that matches one of :data:`OPTION_UNIT_SUFFIXES` only when case is ignored
    (``--max-force-n``) is returned too, so a caller can tell a miss-spelt unit from none.

    >>> unit_suffix("--max-force-N"), unit_suffix("--max-force-n"), unit_suffix("--out")
    ('-N', '-n', None)
    """
    lower = opt.lower()
    for sfx in OPTION_UNIT_SUFFIXES:
        if lower.endswith(sfx.lower()) and len(opt) > len(sfx) + 2:
            return opt[-len(sfx):]
    return None


#: The arguments of the command line being run (set by flexteleop.cli.main), so that an
#: error can name an option the way the user typed it, old spelling included.
TYPED_ARGS: ContextVar[tuple[str, ...]] = ContextVar("flexteleop_typed_args", default=())


def typed_spelling(param: click.Parameter) -> str:
    """How the running command line spells ``param``: the first of its names (hidden
    aliases included) typed before ``--``, else its longest ``--`` name."""
    names = [*param.opts, *param.secondary_opts, *getattr(param, "aliases", ())]
    for token in TYPED_ARGS.get():
        if token == "--":
            break
        for name in names:
            if token == name or (name.startswith("--") and token.startswith(name + "=")):
                return name
    return max((o for o in param.opts if o.startswith("--")), key=len, default=param.opts[0])


class SpeltOption(click.Option):
    """A click option with hidden old spellings, and the library names of its value.

    Parameters
    ----------
    aliases : sequence of str
        Old spellings (``"--max-force-n"``): still parsed, never shown in ``--help``.
    library_names : sequence of str
        Names under which the library reports this option's value in a
        :class:`~flexteleop.errors.ParameterError` when they differ from the option's
        (``--max-force-N`` becomes ``SafetyConfig.max_master_force_N``), so the CLI can
        name the option the user typed (cli/main.py).
    """

    def __init__(self, *args: Any, aliases: Sequence[str] = (),
                 library_names: Sequence[str] = (), **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.aliases = tuple(aliases)
        self.library_names = tuple(library_names)

    def add_to_parser(self, parser: Any, ctx: click.Context) -> None:
        # The parser knows the aliases; help and error hints use self.opts, which don't.
        visible = self.opts
        self.opts = [*visible, *self.aliases]
        try:
            super().add_to_parser(parser, ctx)
        finally:
            self.opts = visible

    def get_error_hint(self, ctx: click.Context | None) -> str:
        # click's "Invalid value for '--rate-Hz'" names an old spelling if it was typed
        typed = typed_spelling(self)
        return f"'{typed}'" if typed in self.aliases else super().get_error_hint(ctx)


def option(*param_decls: str, aliases: Sequence[str] = (),
           library_names: Sequence[str] = (), **attrs: Any) -> Callable[[F], F]:
    """``click.option`` with hidden old spellings and library names (:class:`SpeltOption`)."""
    return click.option(*param_decls, cls=SpeltOption, aliases=aliases,
                        library_names=library_names, **attrs)


def json_option(help: str = "Print the result as JSON.") -> Callable[[F], F]:
    """``--json``: a flag, passed as ``as_json`` (bool)."""
    return click.option("--json", "as_json", is_flag=True, help=help)


def plot_out_option() -> Callable[[F], F]:
    """``--out``: folder for a command's PNG plot and CSV data, passed as ``out``
    (:class:`~pathlib.Path` or None)."""
    return click.option("--out", type=click.Path(path_type=Path), default=None,
                        help="Folder for the PNG plot and CSV data.")


def rate_option(help: str, default: float | None = None,
                show_default: bool = False) -> Callable[[F], F]:
    """``--rate-Hz``: controller rate, Hz, passed as ``rate_hz`` (float or None)."""
    return option("--rate-Hz", "rate_hz", aliases=("--rate-hz",), type=float,
                  default=default, show_default=show_default, help=help)


def delay_option(help: str) -> Callable[[F], F]:
    """``--delay-s``: master–slave delay, s, passed as ``delay_s`` (float, default 0)."""
    return click.option("--delay-s", type=float, default=0.0, show_default=True, help=help)
