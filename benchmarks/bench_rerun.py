"""Benchmark (not a test): a re-run of ``collisio analyze`` with another window or binning.

Three runs of the real CLI, each in a fresh process, timed end to end (wall):

1. ``first``: a fresh OUT (parse + contacts + events + store + observables);
2. ``re-run``: the same OUT with another window and lag binning (the store is
   reused: only the events are replayed);
3. ``fresh``: a new OUT with those same settings (what the re-run must equal).

It prints the three times, the ratio first / re-run, and whether the re-run's
``--json`` equals the fresh run's.  Then the same first run / re-run pair in ONE
process with the imports already warm (``analyze_run``), which separates the
work from the interpreter's start-up and imports (numpy, pandas, xarray,
scipy.stats: seconds on a loaded machine) that every CLI call pays.

Input: by default the readers' benchmark dump (``python benchmarks/make_dumps.py``:
10,000 particles x 200 frames, ``%g``), else the D = 3 d fixture.

Usage::

    .venv/bin/python benchmarks/bench_rerun.py [--dump PATH] [--keep DIR]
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
#: Geometry of the synthetic benchmark slab (box 0..0.071 m wide, base at z = 0).
BIG_FLAGS = ["--dt", "1e-5", "--outlet-width", "0.006", "--outlet-center", "0.0355",
             "--base-z", "0", "--density", "2500", "--friction", "0.5"]
OTHER = ["--window-height", "0.012", "--lag-bins-per-decade", "5"]


def _collisio(args: list[str]) -> tuple[float, dict]:
    exe = Path(sys.executable).with_name("collisio")
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe), "-q", "analyze", *args, "--json"], capture_output=True,
                          text=True, check=False)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"collisio failed ({proc.returncode}): {proc.stderr.strip()}")
    return elapsed, json.loads(proc.stdout)


def _in_process(dump: Path, flags: list[str], work: Path) -> None:
    from collisio.cli.pipeline import AnalysisSettings, analyze_run
    from collisio.cli.runparams import resolve_run_parameters

    kw = {k.lstrip("-").replace("-", "_"): float(v) for k, v in zip(flags[::2], flags[1::2],
                                                                    strict=True)}
    kw["outlet_center"] = kw.pop("outlet_center", None)
    params = resolve_run_parameters([str(dump)], **{k: v for k, v in kw.items()
                                                   if v is not None})
    other = AnalysisSettings(window_height=0.012, lag_bins_per_decade=5)
    analyze_run([str(FIXTURE)], work / "warm", resolve_run_parameters([str(FIXTURE)]))
    t0 = time.perf_counter()
    first = analyze_run([str(dump)], work / "inproc", params)
    t1 = time.perf_counter()
    again = analyze_run([str(dump)], work / "inproc", params, other)
    t2 = time.perf_counter()
    print(f"in one process, imports warm: first {t1 - t0:.2f} s (events "
          f"{first.extract_seconds:.2f} s), re-run {t2 - t1:.2f} s (events "
          f"{again.extract_seconds:.2f} s, {again.frames_extracted} frames parsed): "
          f"{(t1 - t0) / (t2 - t1):.1f} x")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dump", type=Path, default=None)
    ap.add_argument("--keep", type=Path, default=None, help="keep the outputs here")
    ns = ap.parse_args(argv)
    dump = ns.dump or (BIG if BIG.exists() else FIXTURE)
    flags = BIG_FLAGS if dump == BIG else []
    work = ns.keep or Path(tempfile.mkdtemp(prefix="collisio-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        size = os.path.getsize(dump)
        print(f"input {dump} ({size / 1e6:.1f} MB)")
        t_first, _ = _collisio([str(dump), "-o", str(work / "out"), *flags])
        t_rerun, rerun = _collisio([str(dump), "-o", str(work / "out"), *flags, *OTHER])
        t_fresh, fresh = _collisio([str(dump), "-o", str(work / "fresh"), *flags, *OTHER])
        rate = size / 1e6 / t_first
        print(f"first run (fresh store)         {t_first:8.2f} s  ({rate:.1f} MB/s)")
        print(f"re-run, other window + bins     {t_rerun:8.2f} s")
        print(f"fresh run with those settings   {t_fresh:8.2f} s")
        print(f"speed-up of the re-run          {t_first / t_rerun:8.1f} x  (target >= 10 x)")
        print(f"re-run --json == fresh --json   {rerun == fresh}")
        _in_process(dump, flags, work)
    finally:
        if ns.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
