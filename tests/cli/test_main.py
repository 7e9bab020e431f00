"""The ``collisio`` group: --version, --help, lazy subcommands, usage errors as one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from collisio import __version__
from collisio.cli.main import SUBCOMMANDS, cli, main


def test_version():
    res = CliRunner().invoke(cli, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"collisio, version {__version__}"


def test_help_lists_every_subcommand():
    res = CliRunner().invoke(cli, ["--help"])
    assert res.exit_code == 0
    listed = [ln.split()[0] for ln in res.output.split("Commands:")[1].splitlines() if ln.strip()]
    assert listed == sorted(SUBCOMMANDS)


def test_help_imports_no_heavy_module():
    code = ("import sys; from collisio.cli.main import main; main(['--help']); "
            "print(sorted(m for m in ('numpy', 'numba', 'xarray', 'distributed', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).parent).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_every_subcommand_has_help():
    for name in ("info", "analyze", "sweep", "plot", "report"):
        res = CliRunner().invoke(cli, [name, "--help"])
        assert res.exit_code == 0, name
        assert "Usage: " in res.output and "--help" in res.output


def test_usage_errors_are_one_line_exit_2(capsys):
    assert main(["sweep", "x", "--workers", "abc"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("collisio: error: Invalid value for '--workers'")
    assert "(see 'collisio sweep --help')" in err
    assert main(["nosuchcommand"]) == 2
    assert "No such command 'nosuchcommand'" in capsys.readouterr().err
    assert main(["analyze"]) == 2  # DUMPS missing
    assert "Missing argument 'DUMPS... | RUN_DIR'" in capsys.readouterr().err


def test_console_script_exit_code(tmp_path):
    exe = Path(sys.executable).with_name("collisio")
    proc = subprocess.run([str(exe), "info", str(tmp_path / "none")], capture_output=True,
                          text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    proc = subprocess.run([str(exe), "--debug", "info", str(tmp_path / "none")],
                          capture_output=True, text=True)
    assert proc.returncode == 1 and "Traceback" in proc.stderr and "DumpFormatError" in proc.stderr
