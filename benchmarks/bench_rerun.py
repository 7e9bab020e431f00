"""Benchmark (not a test): `collisio analyze` re-runs, `--help`, `--version`, from the shell.

Every row is the real console script in a fresh process, timed end to end
(wall clock, start-up and imports included), side by side in one run of this
script so that they share the machine's load:

1. ``first``: a fresh OUT (parse + contacts + events + store + observables);
2. ``re-run``: the same OUT with another window and lag binning (the store is
   reused: only the stored events are projected again; best of ``--repeat``);
3. ``fresh``: a new OUT with those same settings (what the re-run must equal);
4. ``unchanged``: the same command again (outputs up to date: nothing is
   recomputed nor rewritten; best of ``--repeat``);

for each ``--dump`` (repeatable: e.g. the synthetic dump and a paper-size run,
measured side by side), then, once:

5. ``collisio --version`` and ``collisio --help`` (best of ``--repeat``), and
   for scale ``python -c pass`` and ``python -c "import <m>"`` of the modules a
   re-run cannot avoid today (numpy, pandas, netCDF4).

It prints the times, the ratio first / re-run (the target is >= 10 x), and
whether the re-run's ``--json`` equals the fresh run's.  Then the same first
run / re-run pair in ONE process with the imports already warm
(``analyze_run``), which separates the work from the start-up and imports.

Input: by default the readers' benchmark dump (``python benchmarks/make_dumps.py``:
10,000 particles x 200 frames, ``%g``), else the D = 3 d fixture.

Usage::

    .venv/bin/python benchmarks/bench_rerun.py [--dump PATH ...] [--keep DIR] [--repeat N]
    .venv/bin/python benchmarks/bench_rerun.py --dump benchmarks/data/silo_10000_g.liggghts \\
        --dump /work/campaign_work/D5_mu0.5_dt1e-05/run/traj.dump.gz
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIG = REPO / "benchmarks" / "data" / "silo_10000_g.liggghts"
FIXTURE = REPO / "fixtures" / "silo_D3_clog" / "traj.dump.gz"
#: A small real LIGGGHTS dump (30 particles, 30 frames) to warm the in-process run.
WARM = REPO / "tests" / "readers" / "data" / "liggghts_small" / "multi_scaled_15g.liggghts"
WARM_FLAGS = {"dt": 1e-5, "outlet_width": 0.003, "outlet_center": 0.005, "base_z": 0.0,
              "density": 2500.0}
#: Geometry of the synthetic benchmark slab (box 0..0.071 m wide, base at z = 0).
BIG_FLAGS = ["--dt", "1e-5", "--outlet-width", "0.006", "--outlet-center", "0.0355",
             "--base-z", "0", "--density", "2500", "--friction", "0.5"]
OTHER = ["--window-height", "0.012", "--lag-bins-per-decade", "5"]
#: Modules every re-run still imports (for the import-floor rows; no scipy, no numba).
FLOOR = ("numpy", "pandas", "netCDF4")


def _exe() -> str:
    return str(Path(sys.executable).with_name("collisio"))


def _timed(cmd: list[str]) -> tuple[float, subprocess.CompletedProcess[str]]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:3])}... failed ({proc.returncode}): "
                         f"{proc.stderr.strip()}")
    return elapsed, proc


def _best(cmd: list[str], repeat: int) -> float:
    return min(_timed(cmd)[0] for _ in range(repeat))


def _collisio(args: list[str]) -> tuple[float, dict]:
    elapsed, proc = _timed([_exe(), "-q", "analyze", *args, "--json"])
    return elapsed, json.loads(proc.stdout)


def _in_process(dump: Path, flags: list[str], work: Path) -> None:
    from collisio.workflows.parameters import resolve_run_parameters
    from collisio.workflows.run import AnalysisSettings, analyze_run

    kw = {k.lstrip("-").replace("-", "_"): float(v) for k, v in zip(flags[::2], flags[1::2],
                                                                    strict=True)}
    params = resolve_run_parameters([str(dump)], **kw)
    other = AnalysisSettings(window_height=0.012, lag_bins_per_decade=5)
    analyze_run([str(WARM)], work / "warm", resolve_run_parameters([str(WARM)], **WARM_FLAGS))
    t0 = time.perf_counter()
    first = analyze_run([str(dump)], work / "inproc", params)
    t1 = time.perf_counter()
    again = analyze_run([str(dump)], work / "inproc", params, other)
    t2 = time.perf_counter()
    print(f"in one process, imports warm: first {t1 - t0:.2f} s (events "
          f"{first.extract_seconds:.2f} s), re-run {t2 - t1:.2f} s (events "
          f"{again.extract_seconds:.2f} s, {again.frames_extracted} frames parsed): "
          f"{(t1 - t0) / (t2 - t1):.1f} x")


def _flags(dump: Path) -> list[str]:
    """Geometry flags: the synthetic slab's; none for a dump with a sidecar or the fixture."""
    return BIG_FLAGS if dump.resolve() == BIG.resolve() else []


def _bench_one(dump: Path, work: Path, repeat: int) -> dict[str, float | bool]:
    """The shell rows of one input (first run, re-runs, fresh, unchanged), printed."""
    flags = _flags(dump)
    out, fresh_out = work / "out", work / "fresh"
    for d in (out, fresh_out):
        shutil.rmtree(d, ignore_errors=True)
    size = os.path.getsize(dump)
    print(f"input {dump} ({size / 1e6:.1f} MB); load average {os.getloadavg()[0]:.2f}")
    t_first, _ = _collisio([str(dump), "-o", str(out), *flags])
    rerun_cmd = [str(dump), "-o", str(out), *flags, *OTHER]
    t_rerun, rerun = _collisio(rerun_cmd)
    # later re-runs alternate between two other settings, so none is "unchanged"
    alt = [str(dump), "-o", str(out), *flags, "--window-height", "0.011",
           "--lag-bins-per-decade", "4"]
    for i in range(repeat - 1):
        t_rerun = min(t_rerun, _collisio(alt if i % 2 == 0 else rerun_cmd)[0])
    _collisio(rerun_cmd)
    t_same = min(_collisio(rerun_cmd)[0] for _ in range(repeat))
    t_fresh, fresh = _collisio([str(dump), "-o", str(fresh_out), *flags, *OTHER])
    print(f"  first run (fresh store)             {t_first:8.2f} s  ({size / 1e6 / t_first:.1f}"
          " MB/s)")
    print(f"  re-run, other window + bins         {t_rerun:8.2f} s  (best of {repeat})")
    print(f"  fresh run with those settings       {t_fresh:8.2f} s")
    print(f"  re-run, unchanged (nothing written) {t_same:8.2f} s")
    print(f"  speed-up of the re-run              {t_first / t_rerun:8.1f} x  (target >= 10 x)")
    print(f"  speed-up of the unchanged re-run    {t_first / t_same:8.1f} x")
    print(f"  re-run --json == fresh --json       {rerun == fresh}")
    return {"first": t_first, "rerun": t_rerun, "same": t_same, "equal": rerun == fresh}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dump", type=Path, action="append", default=None,
                    help="input dump (repeat for several, measured in this one run)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the outputs here")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for the short rows")
    ap.add_argument("--no-in-process", action="store_true",
                    help="skip the in-process (imports warm) pair")
    ns = ap.parse_args(argv)
    dumps = ns.dump or [BIG if BIG.exists() else FIXTURE]
    work = ns.keep or Path(tempfile.mkdtemp(prefix="collisio-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        rows = {}
        for k, dump in enumerate(dumps):
            rows[dump] = _bench_one(dump, work / f"input{k}", ns.repeat)
        t_version = _best([_exe(), "--version"], ns.repeat)
        t_help = _best([_exe(), "--help"], ns.repeat)
        t_pass = _best([sys.executable, "-c", "pass"], ns.repeat)
        floor = {m: _best([sys.executable, "-c", f"import {m}"], ns.repeat) for m in FLOOR}
        t_floor = _best([sys.executable, "-c", "import " + ", ".join(FLOOR)], ns.repeat)
        print(f"collisio --version                  {t_version:8.3f} s")
        print(f"collisio --help                     {t_help:8.3f} s")
        print(f"python -c pass                      {t_pass:8.3f} s")
        for m, t in floor.items():
            print(f"python -c 'import {m}'{' ' * (17 - len(m))}{t:8.3f} s")
        print(f"python -c 'import {', '.join(FLOOR)}'  {t_floor:.3f} s  (what a re-run "
              "still imports)")
        print("side by side (shell, s):  first   re-run  ratio  unchanged  ratio  equal  input")
        for dump, r in rows.items():
            print(f"                        {r['first']:7.2f}  {r['rerun']:6.2f}  "
                  f"{r['first'] / r['rerun']:5.1f}x  {r['same']:8.2f}  "
                  f"{r['first'] / r['same']:5.1f}x  {r['equal']!s:5}  {dump.name}")
        if not ns.no_in_process:
            for k, dump in enumerate(dumps):
                _in_process(dump, _flags(dump), work / f"input{k}")
    finally:
        if ns.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
