"""Whole extraction (parse + contacts + events + store) against OVITO just reading the dump.

Input: the readers' benchmark dump (``benchmarks/make_dumps.py``: 10,000
particles x 200 frames, 15 columns, ``%g`` by default).  Make it first::

    python benchmarks/make_dumps.py

Timed in one run, on the same file, warm page cache (the file is read once
before timing):

* ``collisio extract``: ``collisio.workflows.extract(open_dump(path), store)``,
  everything from the text to committed netCDF4 segments (contacts with the
  %g hysteresis correction, begins/ends, exits, frames table, samples every
  100 frames);
* ``collisio read``: the reader alone (the floor of the extraction);
* ``OVITO read``: ``ovito.io.import_file(path)`` then
  ``pipeline.compute(frame)`` for every frame (parsing only, no contacts).

Usage::

    python benchmarks/bench_extract.py [--dump benchmarks/data/silo_10000_g.liggghts]
                                       [--frames N] [--threads 1] [--repeat 3]
                                       [--prefetch 4]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT = HERE / "data" / "silo_10000_g.liggghts"


def run_collisio(path: Path, n_frames: int | None, threads: int,
                 prefetch: int = 0) -> tuple[float, dict]:
    from collisio.events import DataQualityWarning
    from collisio.readers import open_dump
    from collisio.store import EventStore
    from collisio.workflows.extraction import extract

    traj = open_dump(str(path), threads=threads)
    frames = traj if n_frames is None else traj[:n_frames]
    # compile the kernels outside the timing
    tmp0 = tempfile.mkdtemp()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        extract(traj[:2], Path(tmp0) / "warm", dt=1e-5, geometry={"base_z": 0.0},
                material={"density": 2500.0})
    shutil.rmtree(tmp0)
    tmp = tempfile.mkdtemp()
    try:
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataQualityWarning)
            extract(frames, Path(tmp) / "store", dt=1e-5, geometry={"base_z": 0.0},
                    material={"density": 2500.0}, prefetch=prefetch)
        dt = time.perf_counter() - t
        st = EventStore.open(Path(tmp) / "store")
        info = {"frames": st.attrs["n_frames"], "begins": len(st.table("contact_begin")),
                "correction": st.attrs["correction"]}
    finally:
        shutil.rmtree(tmp)
    return dt, info


def run_read(path: Path, n_frames: int | None, threads: int) -> float:
    """collisio's reader alone (the floor of the extraction)."""
    from collisio.readers import open_dump

    t = time.perf_counter()
    traj = open_dump(str(path), threads=threads)
    for _ in traj if n_frames is None else traj[:n_frames]:
        pass
    return time.perf_counter() - t


def run_ovito(path: Path, n_frames: int | None) -> tuple[float, int]:
    from ovito.io import import_file

    t = time.perf_counter()
    pipeline = import_file(str(path))
    n = pipeline.source.num_frames if n_frames is None else n_frames
    for k in range(n):
        data = pipeline.compute(k)
        assert data.particles.count > 0
    return time.perf_counter() - t, n


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dump", type=Path, default=DEFAULT)
    ap.add_argument("--frames", type=int, default=None, help="first N frames only")
    ap.add_argument("--threads", type=int, default=1, help="reader parse threads")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--prefetch", type=int, default=4,
                    help="also time extract(prefetch=N): parse N frames ahead in a thread")
    args = ap.parse_args(argv)
    if not args.dump.exists():
        raise SystemExit(f"{args.dump} is missing: run python benchmarks/make_dumps.py first")
    size = os.path.getsize(args.dump)
    with open(args.dump, "rb") as fh:  # warm the page cache for both
        while fh.read(1 << 24):
            pass
    load0 = f"{os.getloadavg()[0]:.2f}"
    # interleaved rounds, best round per method (bursts of load from other jobs hit both)
    t_c = t_o = t_r = t_p = float("inf")
    n_o = 0
    for _ in range(args.repeat):
        t, info = run_collisio(args.dump, args.frames, args.threads)
        t_c = min(t_c, t)
        t_r = min(t_r, run_read(args.dump, args.frames, args.threads))
        if args.prefetch:
            t_p = min(t_p, run_collisio(args.dump, args.frames, args.threads, args.prefetch)[0])
        try:
            t, n_o = run_ovito(args.dump, args.frames)
            t_o = min(t_o, t)
        except ImportError:
            t_o, n_o = float("nan"), 0
    frac = info["frames"] / n_o if n_o else 1.0
    mb = size / 1e6 * (frac if args.frames else 1.0)
    print(f"load average before: {load0}, after: {os.getloadavg()[0]:.2f} (2 cores shared)")
    print(f"{args.dump.name}: {size / 1e6:.0f} MB, {info['frames']} frames, "
          f"{info['begins']} collisions, correction={info['correction']}")
    print(f"  collisio extract (parse+contacts+events+store) {t_c:7.2f} s  "
          f"{mb / t_c:6.1f} MB/s  {info['frames'] / t_c:6.1f} frames/s")
    if args.prefetch:
        label = f"collisio extract, prefetch={args.prefetch} (read-ahead)"
        print(f"  {label:46s} {t_p:7.2f} s  "
              f"{mb / t_p:6.1f} MB/s  {info['frames'] / t_p:6.1f} frames/s")
    print(f"  collisio open_dump (read only)                 {t_r:7.2f} s  "
          f"{mb / t_r:6.1f} MB/s  {info['frames'] / t_r:6.1f} frames/s")
    print(f"  OVITO import_file + compute (read only)        {t_o:7.2f} s  "
          f"{mb / t_o:6.1f} MB/s  {n_o / t_o:6.1f} frames/s")
    print(f"  OVITO read time / collisio extract time = {t_o / t_c:.2f}")
    if args.prefetch:
        print(f"  OVITO read time / collisio extract (prefetch) time = {t_o / t_p:.2f}")


if __name__ == "__main__":
    main()
