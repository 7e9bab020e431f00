"""Block reader vs frame reader: ``iter_blocks()`` against ``iter_frames()`` on the same dump.

::

    python benchmarks/bench_blocks.py [--region PATH] [--big PATH] [--big-frames 50] [--repeat 3]

1. the every-step region dump (4001 frames of ~55 grains, gz): frames/s and us/frame of
   each reader in one process (best of ``--repeat``, interleaved, after one warm-up pass
   that loads the kernels), then the wall and CPU time of a fresh process that opens the
   dump and reads every frame, or every block (start-up, imports and kernel loads
   included; best of ``--repeat``);
2. the same region dump decompressed to a temporary plain file (the parse without the
   gz decompression);
3. the first ``--big-frames`` frames of the 10,000-grain ``%g`` dump (plain): the same
   two readers, which should be equally fast there (the time is in the parse).

The machine is shared: the load average is printed with each section.
"""

from __future__ import annotations

import argparse
import gzip
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from itertools import islice
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
REGION = DATA / "region_D5_flow300000_rec4000" / "traj.dump.gz"
BIG = DATA / "silo_10000_g.liggghts"

_SCRIPT = """
import sys
from collisio.readers import open_dump
t = open_dump(sys.argv[1])
n = 0
if sys.argv[2] == "blocks":
    for b in t.iter_blocks():
        n += b.n_frames
else:
    for f in t.iter_frames():
        n += 1
print(n)
"""


def load_average() -> str:
    """The 1/5/15-minute load averages, for the record."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def read_frames(path: Path, limit: int | None) -> int:
    """Frames read by ``iter_frames`` (at most `limit`)."""
    from collisio.readers import open_dump

    return sum(1 for _ in islice(open_dump(str(path)).iter_frames(), limit))


def read_blocks(path: Path, limit: int | None) -> int:
    """Frames read by ``iter_blocks`` (the blocks holding the first `limit`)."""
    from collisio.readers import open_dump

    n = 0
    for b in open_dump(str(path)).iter_blocks():
        n += b.n_frames
        if limit is not None and n >= limit:
            break
    return n


def best_of(fns: dict[str, Callable[[], int]], repeat: int) -> dict[str, tuple[float, int]]:
    """Best wall seconds and frames of each reader, the readers interleaved."""
    out: dict[str, tuple[float, int]] = {}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            n = fn()
            dt = time.perf_counter() - t0
            if name not in out or dt < out[name][0]:
                out[name] = (dt, n)
    return out


def report(title: str, rows: dict[str, tuple[float, int]]) -> None:
    """Print frames/s and us/frame of each reader and the ratio frames/blocks."""
    print(f"{title}  (load {load_average()})")
    for name, (dt, n) in rows.items():
        print(f"  {name:8s} {n:6d} frames  {dt:8.3f} s  {n / dt:10.0f} frames/s  "
              f"{1e6 * dt / n:8.1f} us/frame")
    ratio = (rows["frames"][0] / rows["frames"][1]) / (rows["blocks"][0] / rows["blocks"][1])
    print(f"  blocks are {ratio:.2f}x as fast per frame")


def process_time(path: Path, mode: str, repeat: int) -> tuple[float, float]:
    """Best wall seconds (and that run's CPU seconds) of a fresh process reading `path`."""
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(path), mode],
                                stdout=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise SystemExit(f"bench_blocks: the {mode} process failed")
        row = (wall, usage.ru_utime + usage.ru_stime)
        if best is None or row[0] < best[0]:
            best = row
    assert best is not None
    return best


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", type=Path, default=REGION)
    ap.add_argument("--big", type=Path, default=BIG)
    ap.add_argument("--big-frames", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    region = args.region
    read_blocks(region, 10)  # warm-up: the kernels' caches are loaded (or compiled) once
    read_frames(region, 10)
    rows = best_of({"frames": lambda: read_frames(region, None),
                    "blocks": lambda: read_blocks(region, None)}, args.repeat)
    report(f"1. {region} (one process, best of {args.repeat})", rows)
    print(f"   whole process (best of {args.repeat}; load {load_average()})")
    walls = {}
    for mode in ("frames", "blocks"):
        wall, cpu = process_time(region, mode, args.repeat)
        walls[mode] = wall
        print(f"  {mode:8s} wall {wall:6.2f} s  CPU {cpu:6.2f} s")
    print(f"  blocks: {walls['frames'] / walls['blocks']:.2f}x faster end to end")

    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / "traj.dump"
        with gzip.open(region, "rb") as src, open(plain, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 22)
        rows = best_of({"frames": lambda: read_frames(plain, None),
                        "blocks": lambda: read_blocks(plain, None)}, args.repeat)
        report(f"2. the same, decompressed ({plain.stat().st_size / 1e6:.0f} MB plain text)",
               rows)

    if args.big.exists():
        k = args.big_frames
        rows = best_of({"frames": lambda: read_frames(args.big, k),
                        "blocks": lambda: read_blocks(args.big, k)}, args.repeat)
        report(f"3. {args.big}, first ~{k} frames (best of {args.repeat})", rows)
    else:
        print(f"3. skipped: {args.big} is missing (benchmarks/make_dumps.py)")


if __name__ == "__main__":
    main()
