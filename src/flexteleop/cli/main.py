"""Entry point of the ``flexteleop`` command.

Subcommands live in their own modules and are imported only when called, so that
``flexteleop --help`` does not pay for numba or matplotlib. Errors the library raises on
purpose (:class:`~flexteleop.errors.FlexTeleopError`) become one ``error: ...`` line on
stderr and exit status 1; usage errors exit 2 (click's convention).
"""

from __future__ import annotations

import importlib
import sys

import click

from flexteleop.errors import FlexTeleopError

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


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(_COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS:
            return None
        module, attr, _ = _COMMANDS[cmd_name]
        cmd = getattr(importlib.import_module(module), attr)
        if not isinstance(cmd, click.Command):  # pragma: no cover - programming error
            raise TypeError(f"{module}.{attr} is not a click command")
        return cmd

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Help from the table: listing commands must not import them all.
        with formatter.section("Commands"):
            formatter.write_dl([(name, h) for name, (_, _, h) in _COMMANDS.items()])


@click.group(cls=_LazyGroup)
@click.option("--quiet", "-q", is_flag=True, help="No progress bars.")
@click.version_option(package_name="flexteleop")
@click.pass_context
def cli(ctx: click.Context, quiet: bool) -> None:
    """Simulate, analyse and run force-feedback teleoperation of flexible surgical robots.

    All quantities are SI (m, N, s, rad) unless a flag's name says otherwise.
    """
    ctx.ensure_object(dict)
    ctx.obj["quiet"] = quiet


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; library errors become a message on stderr and exit status 1."""
    try:
        cli.main(args=argv, prog_name="flexteleop", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except FlexTeleopError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)


if __name__ == "__main__":  # pragma: no cover
    main()
