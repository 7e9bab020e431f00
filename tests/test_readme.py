"""The README runs as written: every ``collisio ...`` line and every Python block.

They run in a scratch folder laid out with the README's paths, whose contents are the
bundled fixtures and the committed campaign:

- ``runs/D5``: a copy of the real D = 6 d fixture run folder (``runs/*`` is that one run);
- ``old/dump.119000.liggghts``: its trajectory alone, without sidecar or log (the README's
  "old dumps" line, whose flags are that run's geometry);
- ``results/campaign``: a copy of the committed campaign (its 36 paper cases are done, so
  the paper-grid lines simulate nothing).

Lines that cannot run as written within a test are changed, visibly: ``collisio simulate``
runs with its README arguments plus the size flags of a tiny silo (LIGGGHTS, a few seconds)
into ``sim/``; a ``campaign`` line whose grid still has cases to simulate (the avalanche
grid) is listed (``--list``) instead of run, so that no test ever starts a campaign
simulation.  Everything is done once per module.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.datafiles import D6_FLOW_RUN

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
CAMPAIGN = REPO / "results" / "campaign" / "results"
#: Size flags of a tiny silo (the simulate tests' TINY run), appended to the simulate line.
TINY = ["-W", "12", "-H", "24", "--flow-steps", "10000", "--record-steps", "1000",
        "--sparse-every", "250", "--set", "fill_fraction=0.5", "--set", "fill_slab_d=6.0",
        "--set", "fill_batch_steps=2500", "--set", "check_every=500"]

pytestmark = pytest.mark.liggghts


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def readme_commands() -> list[str]:
    """Every ``collisio ...`` command of the README's bash blocks (``a && b`` gives two)."""
    out = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            code = line.split("  #", 1)[0].strip()
            for part in code.split("&&"):
                part = part.strip()
                if part.startswith("collisio "):
                    out.append(part)
    return out


def _cli() -> list[str]:
    return [sys.executable, "-m", "collisio.cli.main"]


@pytest.fixture(scope="module")
def ran(tmp_path_factory, liggghts_bin) -> dict:
    work = tmp_path_factory.mktemp("readme")
    shutil.copytree(D6_FLOW_RUN, work / "runs" / "D5")
    (work / "old").mkdir()
    shutil.copy(D6_FLOW_RUN / "traj.dump.gz", work / "old" / "dump.119000.liggghts")
    (work / "results" / "campaign" / "results").mkdir(parents=True)
    for f in CAMPAIGN.iterdir():
        shutil.copy(f, work / "results" / "campaign" / "results" / f.name)
    (work / "docs").mkdir()
    results: dict[str, subprocess.CompletedProcess] = {}
    for cmd in readme_commands():
        args = shlex.split(cmd)[1:]
        if args[0] == "simulate":
            args = [args[0], "sim/" + Path(args[1]).name, *args[2:], *TINY,
                    "--liggghts", liggghts_bin]
        elif args[0] == "campaign" and "--write-up" not in args and "--list" not in args:
            grid = args[args.index("--grid"):args.index("--grid") + 2] if "--grid" in args \
                else []
            state = subprocess.run([*_cli(), "campaign", args[1], *grid, "--list"], cwd=work,
                                   capture_output=True, text=True, timeout=120, check=True)
            if any(not line.endswith("\tdone") for line in state.stdout.splitlines()):
                args = [*args, "--list"]  # it would simulate: list the cases instead
        argv = [*_cli(), *args]
        if any(ch in cmd for ch in "*?"):  # the shell expands the README's globs
            argv = ["bash", "-c", " ".join(shlex.quote(a) for a in _cli()) + " "
                    + " ".join(args)]
        results[cmd] = subprocess.run(argv, cwd=work, capture_output=True, text=True,
                                      timeout=900, check=False)
    py = []
    for code in _blocks("python"):
        py.append(subprocess.run([sys.executable, "-c", code], cwd=work, capture_output=True,
                                 text=True, timeout=600, check=False))
    return {"work": work, "cli": results, "python": py}


def test_the_readme_has_the_lines_this_test_runs():
    cmds = readme_commands()
    verbs = [c.split()[1] for c in cmds]
    assert len(cmds) >= 13
    for verb in ("simulate", "info", "analyze", "sweep", "plot", "report", "campaign"):
        assert verb in verbs
    assert len(_blocks("python")) >= 2


def test_every_collisio_line_runs(ran):
    for cmd, proc in ran["cli"].items():
        assert proc.returncode == 0, (cmd, proc.stderr[-2000:])
        assert "Traceback" not in proc.stderr, cmd


def test_what_the_lines_made(ran):
    work, cli = ran["work"], ran["cli"]
    assert json.loads((work / "sim" / "D5" / "run.json").read_text())["sidecar_version"] == 1
    folder_info = next(p for c, p in cli.items() if c == "collisio info runs/D5")
    assert "runs/D5/traj.dump.gz" in folder_info.stdout and "log.liggghts" in folder_info.stdout
    replay = next(p for c, p in cli.items() if "--window-height" in c and "--json" in c)
    assert json.loads(replay.stdout)["n_frames"] == 1501
    ref = json.loads((work / "out" / "D5" / "summary.json").read_text())
    assert ref["parameters"]["dt"]["source"] == "sidecar"
    old = next(p for c, p in cli.items() if c.startswith("collisio analyze old/"))
    # no density anywhere: one warning line (on stderr) names the flag, the rest is computed
    density = [line for line in old.stderr.splitlines() if "--density" in line]
    assert len(density) == 1 and density[0].startswith("collisio: warning: ")
    assert "--density" not in old.stdout
    # the old dump, with the flags and no sidecar, gives the sidecar run's collisions
    counted = next(line for line in old.stdout.splitlines()
                   if line.startswith("collisions in the window"))
    assert int(counted.split()[-1]) == ref["summary"]["collisions_in_window"]
    assert (work / "out" / "sweep" / "combined.nc").is_file()
    assert (work / "out" / "sweep" / "report.html").stat().st_size > 10_000
    page = (work / "docs" / "reproduction.md").read_text()
    assert "Table I" in page
    write_up = next(p for c, p in cli.items() if "--write-up" in c)
    assert "Γ*(D): a" in write_up.stdout  # Table I printed, fitted from the committed results
    listed = next(p for c, p in cli.items() if "--grid avalanche" in c)
    assert "D3_mu0.5_dt1e-05_avalanche\tdone" in listed.stdout


def test_every_python_block_runs(ran):
    first, plugins = ran["python"][:2]
    assert first.returncode == 0, first.stderr[-2000:]
    lines = first.stdout.splitlines()
    assert lines[0] == "1501 frames"
    assert "'source': 'sidecar'" in lines[1]
    assert float(lines[2].split()[0]) > 0.3  # phi in a window 0.008 m high
    assert plugins.returncode == 0, plugins.stderr[-2000:]
    assert plugins.stdout.startswith("630 grains,")
    for proc in ran["python"]:
        assert proc.returncode == 0, proc.stderr[-2000:]
