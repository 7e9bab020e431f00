"""Benchmark (not a test): ``EventExtractor.process_block`` against ``process`` per frame.

The every-step region dump (4001 frames of about 55 grains) costs far more in
per-frame Python than in arithmetic.  This reads every frame into memory first
(``open_dump(...).iter_frames()``), builds the extractor's configuration as the
extraction workflow does from the run's ``run.json`` (``correction="none"``, the
sidecar's dt, base, material, outlet and clog log, ``sample_every=100``; or
``--correction hysteresis`` at the dump's precision), then
times, best of ``--repeat``, CPU time of this process:

* ``process``: ``for f in frames: ex.process(f)`` then ``ex.flush()``;
* ``process_block``: the frames as :class:`~collisio.readers.block.FrameBlock`
  blocks of each ``--block`` size (built beforehand, not timed), ``ex.process_block(b)``
  for each, then ``ex.flush()``;

and checks that both give the same tables, bit for bit.  It prints µs per frame.

Usage::

    .venv/bin/python benchmarks/bench_process_block.py [--repeat 3] [--block 4096 256 16]
        [--correction none|hysteresis]
        [--dump benchmarks/data/region_D5_flow300000_rec4000/traj.dump.gz]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.readers import open_dump
from collisio.readers.block import FrameBlock
from collisio.sidecar import load_sidecar

HERE = Path(__file__).resolve().parent
DEFAULT = HERE / "data" / "region_D5_flow300000_rec4000" / "traj.dump.gz"


def workflow_config(sidecar: dict[str, Any], dump_interval: int, correction: str = "none",
                    precision: int | None = None) -> ExtractorConfig:
    """The configuration ``workflows.extraction`` builds for the run.

    Parameters
    ----------
    sidecar : dict
        The run's ``run.json``.
    dump_interval : int
        Steps between frames.
    correction : str
        ``"none"`` (the workflow's choice for a full-precision dump) or ``"hysteresis"``.
    precision : int or None
        Significant digits of the positions (the first frame's).

    Returns
    -------
    ExtractorConfig
    """
    geo = sidecar.get("geometry") or {}
    mat = sidecar.get("material") or {}

    def opt(v: Any) -> float | None:
        return None if v is None else float(v)

    return ExtractorConfig(
        dt=float(sidecar["dt"]), dump_interval=int(dump_interval), base_z=opt(geo.get("base_z")),
        correction=correction, precision=precision, sample_every=100,
        radius=None if mat.get("diameter") is None else float(mat["diameter"]) / 2,
        density=opt(mat.get("density")),
        n_particles=None if sidecar.get("n_particles") is None else int(sidecar["n_particles"]),
        sidecar_clogs=list(sidecar.get("clogs") or []),
        outlet_center_x=opt(geo.get("outlet_center_x")), outlet_width=opt(geo.get("outlet_width")))


def cpu() -> float:
    """CPU seconds (user + system) of this process (``clock_gettime``, not clock ticks)."""
    return time.process_time()


def run_pass(config: ExtractorConfig, items: list, blocks: bool) -> tuple[float, dict]:
    """CPU seconds of ``process`` over frames (or ``process_block`` over blocks), and the
    flushed tables."""
    ex = EventExtractor(config)
    step = ex.process_block if blocks else ex.process
    t0 = cpu()
    for item in items:
        step(item)
    tables = ex.flush()
    return cpu() - t0, tables


def same_tables(a: dict, b: dict) -> bool:
    """Whether two sets of tables are equal bit for bit (dtypes and bytes)."""
    return a.keys() == b.keys() and all(
        a[t].keys() == b[t].keys() and all(
            a[t][c].dtype == b[t][c].dtype and a[t][c].shape == b[t][c].shape
            and a[t][c].tobytes() == b[t][c].tobytes() for c in a[t]) for t in a)


def main() -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dump", type=Path, default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--block", type=int, nargs="+", default=[4096, 256, 16])
    ap.add_argument("--correction", choices=("none", "hysteresis"), default="none")
    args = ap.parse_args()
    frames = list(open_dump(args.dump).iter_frames())
    sidecar = load_sidecar(args.dump.parent / "run.json")
    steps = np.array([f.step for f in frames])
    interval = (sidecar.get("dumps", {}).get("trajectory", {}) or {}).get("interval")
    config = workflow_config(sidecar, interval or int(steps[1] - steps[0]), args.correction,
                             frames[0].precision)
    nat = np.array([f.natoms for f in frames])
    print(f"{args.dump}: {len(frames)} frames, {nat.mean():.1f} grains per frame; "
          f"correction {args.correction}; load average {os.getloadavg()[0]:.2f} (2 cores "
          f"shared); CPU time, best of {args.repeat}")
    run_pass(config, frames[:50], False)  # compile / load the kernels
    run_pass(config, [FrameBlock.from_frames(frames[:50])], True)
    n = len(frames)
    best_f = np.inf
    for _ in range(args.repeat):
        tf, ta = run_pass(config, frames, False)
        best_f = min(best_f, tf)
    print(f"process                    {best_f / n * 1e6:8.1f} us/frame  ({best_f:.3f} s)")
    for size in args.block:
        blocks = [FrameBlock.from_frames(frames[k: k + size]) for k in range(0, n, size)]
        best_b = np.inf
        for _ in range(args.repeat):
            tb, tbl = run_pass(config, blocks, True)
            best_b = min(best_b, tb)
        if not same_tables(ta, tbl):
            raise SystemExit(f"process_block's tables (blocks of {size}) differ from process's")
        print(f"process_block (block {size:5d}) {best_b / n * 1e6:8.1f} us/frame  "
              f"({best_b:.3f} s)  x{best_f / best_b:.1f}")
    print("tables identical; rows: " + ", ".join(
        f"{t} {len(next(iter(c.values())))}" for t, c in ta.items()))
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
