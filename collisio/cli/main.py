"""The ``collisio`` command: a click group whose subcommands load lazily.

Each subcommand lives in its own module ``collisio.cli.<name>`` and exposes a
click command called ``command``.  Importing a subcommand's module only when it
is invoked keeps ``collisio --help`` fast (no numba, xarray or dask at start).
"""

from __future__ import annotations

import importlib
import logging
import sys
import warnings

import click

from collisio import __version__
from collisio.errors import CollisioError

#: name -> (module, one-line help shown by ``collisio --help``)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("collisio.cli.simulate", "Run the bundled LIGGGHTS silo deck."),
    "info": ("collisio.cli.info", "Describe dump files: frames, steps, columns, precision."),
    "analyze": ("collisio.cli.analyze", "Extract events and observables from dumps."),
    "sweep": ("collisio.cli.sweep", "Analyze many runs in parallel on dask and fit them."),
    "plot": ("collisio.cli.plot", "Plot analogues of the paper's Figs. 4-7."),
    "report": ("collisio.cli.report", "Write a self-contained HTML report."),
    "campaign": ("collisio.cli.campaign", "Run the paper's simulation grid, resumably."),
}


class LazyGroup(click.Group):
    """A click group that imports a subcommand's module on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(SUBCOMMANDS)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The subcommands with their one-line help, without importing their modules."""
        with formatter.section("Commands"):
            formatter.write_dl([(name, SUBCOMMANDS[name][1]) for name in self.list_commands(ctx)])

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in SUBCOMMANDS:
            return None
        module_name, short_help = SUBCOMMANDS[cmd_name]
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise

            @click.command(cmd_name, short_help=short_help)
            def _missing() -> None:
                raise click.UsageError(f"'{cmd_name}' is not available in this build")

            return _missing
        return module.command


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="collisio")
@click.option("-v", "--verbose", count=True, help="More log output (repeatable).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors; no progress bars.")
@click.option("--debug", is_flag=True, help="Show tracebacks for user errors.")
@click.pass_context
def cli(ctx: click.Context, verbose: int, quiet: bool, debug: bool) -> None:
    """collisio: collision statistics from LIGGGHTS/LAMMPS dump trajectories."""
    levels = (logging.WARNING, logging.INFO, logging.DEBUG)
    level = logging.ERROR if quiet else levels[min(verbose, 2)]
    logging.basicConfig(level=level, format="collisio: %(message)s", stream=sys.stderr)
    ctx.ensure_object(dict)
    ctx.obj.update(verbose=verbose, quiet=quiet, debug=debug)
    ctx.with_resource(OneLineWarnings(quiet=quiet))


def warning_line(message: object) -> str:
    """The one ``collisio: warning: ...`` line of a warning's message."""
    text = " ".join(str(message).split())
    return f"collisio: warning: {text}"


class OneLineWarnings(warnings.catch_warnings):
    """Within the block, each Python warning is one ``collisio: warning: ...`` line on
    stderr (no category, no source path or line), each text once; none with `quiet`."""

    def __init__(self, quiet: bool = False) -> None:
        super().__init__()
        self._quiet = quiet
        self._seen: set[str] = set()

    def __enter__(self):
        out = super().__enter__()
        if self._quiet:
            warnings.simplefilter("ignore")

        def show(message, category, filename, lineno, file=None, line=None):
            text = warning_line(message)
            if text not in self._seen:
                self._seen.add(text)
                click.echo(text, err=True)

        warnings.showwarning = show
        return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; maps user errors to one line and exit code 2.

    User errors are :class:`~collisio.errors.CollisioError` (bad input files,
    parameters, stores) and click's usage errors (a bad flag or value): each is
    printed as one ``collisio: error: ...`` line on stderr, without traceback
    unless ``--debug``.  Ctrl-C exits with 130.
    """
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        cli.main(args=argv, prog_name="collisio", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("collisio: aborted", err=True)
        return 130
    except click.ClickException as exc:
        hint = ""
        if isinstance(exc, click.UsageError) and exc.ctx is not None:
            hint = f" (see '{exc.ctx.command_path} --help')"
        click.echo(f"collisio: error: {exc.format_message()}{hint}", err=True)
        return 2
    except click.exceptions.Exit as exc:
        return int(exc.exit_code or 0)
    except CollisioError as exc:
        if debug:
            raise
        click.echo(f"collisio: error: {exc}", err=True)
        return 2
    except KeyboardInterrupt:
        click.echo("collisio: interrupted; run the same command again to resume", err=True)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
