"""Benchmark (not a test): ``collisio analyze`` as a user times it, against OVITO only reading.

Every row is a whole process (start-up, imports and numba cache loads included),
timed end to end, best of ``--repeat``, side by side in one run of this script so
that the rows share the machine's load (the 1-minute load average is printed with
them).  The peer is OVITO's ``import_file`` reading the same frames and touching
the same columns (positions, velocities, radii): it reads, it does not analyze, so
a ratio <= 1 means collisio's whole analysis costs less than OVITO's read alone.

Rows (each also prints the peak RSS of the process, from ``wait4``):

1. ``big``: 10,000 grains x 200 frames at ``%g`` (``benchmarks/make_dumps.py``);
   ``analyze --json`` with a fresh output folder / OVITO read.
2. ``region``: an every-step region dump of a real silo run of the bundled deck
   (``--region PATH``, else made here with ``collisio simulate`` and cached in
   ``benchmarks/data/``) / OVITO read.
3. ``start-up``: a 2-frame dump cut from the region dump / OVITO read.
4. ``files``: the region dump split into one file per frame, as LIGGGHTS writes
   ``dump*.liggghts`` by default / the same frames in one file (both collisio).
5. ``cores``: the big dump pinned to one core (``taskset -c 0``) / on both cores.
6. ``growth``: 1000 frames of the big dump against 200 (``--big-long``):
   marginal throughput (extra MB over extra seconds) and the ratio of peak RSS;
   ``cores-long``: row 5 on the 1000 frames (less of the time is start-up there).

Usage::

    .venv/bin/python benchmarks/make_dumps.py --frames 1000   # once, ~1.5 GB (for row 6)
    .venv/bin/python benchmarks/bench_analyze.py [--region PATH] [--repeat 2] [--skip-long]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "benchmarks" / "data"
MARKER = b"ITEM: TIMESTEP"
#: Geometry of the synthetic benchmark slab (see bench_rerun.py).
BIG_FLAGS = ["--dt", "1e-5", "--outlet-width", "0.006", "--outlet-center", "0.0355",
             "--base-z", "0", "--density", "2500", "--friction", "0.5"]

OVITO_READ = """
import sys
from ovito.io import import_file
pipeline = import_file(sys.argv[1:] if len(sys.argv) > 2 else sys.argv[1])
n = 0
for i in range(pipeline.source.num_frames):
    p = pipeline.source.compute(i).particles
    n += len(p.positions) + len(p["Velocity"]) + len(p["Radius"])
print(n)
"""


def _exe() -> str:
    return str(Path(sys.executable).with_name("collisio"))


def run_process(cmd: Sequence[str]) -> tuple[float, float, float]:
    """Run `cmd` to completion; return (wall seconds, peak RSS in MiB, CPU seconds) of
    that process (CPU: user + system, from ``wait4``; steadier than the wall time when
    other processes share the cores)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(list(cmd), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"bench_analyze: {' '.join(cmd)} failed ({proc.returncode}):\n{err}")
    return wall, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime


def best(cmd: Sequence[str], repeat: int, fresh: Path | None = None
         ) -> tuple[float, float, float]:
    """Best wall time (and the peak RSS and CPU seconds of that run) of `repeat` runs.

    `fresh` is removed before each run, so that ``analyze`` starts from scratch.
    """
    rows = []
    for _ in range(repeat):
        if fresh is not None:
            shutil.rmtree(fresh, ignore_errors=True)
        rows.append(run_process(cmd))
    return min(rows)


def analyze_cmd(dumps: Sequence[Path | str], out: Path, flags: Sequence[str],
                pin: str | None = None) -> list[str]:
    """The ``collisio analyze --json`` command line (optionally pinned with taskset)."""
    cmd = [_exe(), "analyze", *map(str, dumps), "-o", str(out), "--json", *flags]
    return ["taskset", "-c", pin, *cmd] if pin else cmd


def ovito_cmd(dumps: Sequence[Path | str]) -> list[str]:
    """A fresh Python process reading `dumps` with OVITO (positions, velocities, radii)."""
    return [sys.executable, "-c", OVITO_READ, *map(str, dumps)]


def head_frames(src: Path, dst: Path, nframes: int) -> Path:
    """Write the first `nframes` frames of the text dump `src` (plain or gz) to `dst`."""
    import gzip

    opener = gzip.open if src.suffix == ".gz" else open
    count = 0
    with opener(src, "rb") as fin, open(dst, "wb") as fout:
        for line in fin:
            if line.startswith(MARKER):
                count += 1
                if count > nframes:
                    break
            fout.write(line)
    return dst


def split_frames(src: Path, folder: Path) -> list[Path]:
    """Split `src` into one plain file per frame, named ``dump<step>.liggghts``."""
    import gzip

    folder.mkdir(parents=True, exist_ok=True)
    opener = gzip.open if src.suffix == ".gz" else open
    paths: list[Path] = []
    out = None
    expect_step = False
    with opener(src, "rb") as fin:
        for line in fin:
            if line.startswith(MARKER):
                if out is not None:
                    out.close()
                expect_step = True
                head = line
                continue
            if expect_step:
                path = folder / f"dump{int(line)}.liggghts"
                paths.append(path)
                out = open(path, "wb")  # noqa: SIM115 - closed at the next frame
                out.write(head)
                expect_step = False
            out.write(line)
    if out is not None:
        out.close()
    return paths


def make_region(flow_steps: int, record_steps: int) -> Path:
    """Run the bundled deck at paper size and return its every-step region dump (cached)."""
    run = DATA / f"region_D5_flow{flow_steps}_rec{record_steps}"
    dump = run / "traj.dump.gz"
    if dump.exists():
        return dump
    DATA.mkdir(parents=True, exist_ok=True)
    print(f"making the region dump with LIGGGHTS in {run} (paper size, D = 5 d) ...",
          flush=True)
    subprocess.run([_exe(), "simulate", str(run), "-D", "5", "--flow-steps", str(flow_steps),
                    "--record-steps", str(record_steps), "--force"], check=True)
    return dump


def _size(path: Path) -> int:
    """Bytes of a file, or of the files under a folder (0 when missing)."""
    if path.is_file():
        return path.stat().st_size
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) if path.is_dir() else 0


def load_average() -> str:
    """The machine's 1/5/15-minute load averages, for the record."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def ratio_line(name: str, a: tuple[float, ...], b: tuple[float, ...], what: str,
               target: str) -> None:
    """Print one side-by-side row: times, ratio a/b, CPU seconds and peak RSS of each, the
    target."""
    print(f"{name:10s} {a[0]:8.2f} s {b[0]:8.2f} s  ratio {a[0] / b[0]:5.2f}  "
          f"CPU {a[2]:6.2f} / {b[2]:6.2f} s  RSS {a[1]:6.0f} / {b[1]:6.0f} MiB  "
          f"({what}; target {target})  load {load_average()}", flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", type=Path, default=DATA / "silo_10000_g.liggghts",
                    help="the 10k x 200 %%g dump (benchmarks/make_dumps.py)")
    ap.add_argument("--big-long", type=Path, default=None,
                    help="the 10k x 1000 %%g dump (make_dumps.py --frames 1000 --out DIR)")
    ap.add_argument("--region", type=Path, default=None,
                    help="an every-step region dump with its run.json (default: made here)")
    ap.add_argument("--flow-steps", type=int, default=300000)
    ap.add_argument("--record-steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--skip-long", action="store_true", help="skip row 6 (growth)")
    ns = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="collisio-bench-analyze-"))
    try:
        print(f"machine: {os.cpu_count()} cores, load {load_average()}; best of {ns.repeat}")
        print(f"{'row':10s} {'collisio':>10s} {'peer':>10s}")
        out = work / "out"
        region = ns.region or make_region(ns.flow_steps, ns.record_steps)
        two = head_frames(region, work / "two.liggghts", 2)
        sidecar = region.parent / "run.json"
        side = ["--sidecar", str(sidecar)] if sidecar.exists() else []
        # as an installed package has: its bytecode (a sandbox may set PYTHONDONTWRITEBYTECODE,
        # and collisio's ~60 modules then compile from source in every process, ~0.08 s)
        subprocess.run([sys.executable, "-m", "compileall", "-q",
                        str(Path(__file__).resolve().parents[1] / "collisio")], check=True)
        warm = run_process(analyze_cmd([two], out, side))  # numba caches compiled and warm
        print(f"{'warm-up':10s} {warm[0]:8.2f} s  (first analyze: fills numba's cache)")
        if ns.big.exists():
            a = best(analyze_cmd([ns.big], out, BIG_FLAGS), ns.repeat, out)
            b = best(ovito_cmd([ns.big]), ns.repeat)
            ratio_line("big", a, b, "analyze / OVITO read, 10k x 200 %g", "<= 1.0")
            print(f"{'disk':10s} event store {_size(out / 'events') / 1e6:.0f} MB, "
                  f"tables.npz {_size(out / 'tables.npz') / 1e6:.1f} MB (a cache: no second "
                  "copy of the store)", flush=True)
            one = best(analyze_cmd([ns.big], out, BIG_FLAGS, pin="0"), ns.repeat, out)
            print(f"{'cores':10s} {one[0]:8.2f} s {a[0]:8.2f} s  speed-up 2 cores / 1 core "
                  f"{one[0] / a[0]:5.2f}  CPU {one[2]:6.2f} / {a[2]:6.2f} s  (target >= 1.7)  "
                  f"load {load_average()}", flush=True)
        else:
            print(f"big: {ns.big} is missing (python benchmarks/make_dumps.py); rows 1, 5 skipped")
        a = best(analyze_cmd([region], out, side), ns.repeat, out)
        b = best(ovito_cmd([region]), ns.repeat)
        ratio_line("region", a, b, f"analyze / OVITO read, {region.name}", "<= 1.0")
        a = best(analyze_cmd([two], out, side), ns.repeat, out)
        b = best(ovito_cmd([two]), ns.repeat)
        ratio_line("start-up", a, b, "2-frame dump, analyze / OVITO read", "<= 1.0")
        files = split_frames(region, work / "files")
        plain = work / "region.liggghts"
        with open(plain, "wb") as fout:
            for p in files:
                fout.write(p.read_bytes())
        a = best(analyze_cmd(files, out, side), ns.repeat, out)
        b = best(analyze_cmd([plain], out, side), ns.repeat, out)
        ratio_line("files", a, b, f"{len(files)} one-frame files / one file", "<= 1.2")
        if not ns.skip_long and ns.big_long is not None and ns.big_long.exists():
            short = best(analyze_cmd([ns.big], out, BIG_FLAGS), ns.repeat, out)
            long_ = best(analyze_cmd([ns.big_long], out, BIG_FLAGS), ns.repeat, out)
            extra_mb = (ns.big_long.stat().st_size - ns.big.stat().st_size) / 1e6
            rate = extra_mb / max(long_[0] - short[0], 1e-9)
            cpu_rate = extra_mb / max(long_[2] - short[2], 1e-9)
            print(f"{'growth':10s} {long_[0]:8.2f} s {short[0]:8.2f} s  marginal "
                  f"{rate:6.0f} MB/s (target >= 300; per CPU second {cpu_rate:6.0f} MB/s)  "
                  f"peak RSS 1000/200 frames {long_[1] / short[1]:4.2f} ({long_[1]:.0f} / "
                  f"{short[1]:.0f} MiB; target <= 1.1)  load {load_average()}", flush=True)
            one = best(analyze_cmd([ns.big_long], out, BIG_FLAGS, pin="0"), ns.repeat, out)
            print(f"{'cores-long':10s} {one[0]:8.2f} s {long_[0]:8.2f} s  speed-up 2 cores / "
                  f"1 core {one[0] / long_[0]:5.2f}  CPU {one[2]:6.2f} / {long_[2]:6.2f} s  "
                  f"(1000 frames; target >= 1.7)  load {load_average()}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
