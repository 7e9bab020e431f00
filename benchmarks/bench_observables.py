"""Throughput of the observables' projection on paper-scale synthetic event tables.

No peer computes Γ, φ, Γ* or T_L from events, so this prints collisio's own
throughput only: ``analyze_tables`` on 1e6 collisions, 2e6 sample rows and
20,000 frames, and the exact disk-rectangle intersection areas behind φ.

    .venv/bin/python benchmarks/bench_observables.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from collisio.observables import analyze_tables
from collisio.observables.area import disk_rectangle_area

D, XC, DT = 1e-2, 0.025, 1e-5


def synthetic_tables(rng: np.random.Generator, n_frames: int, n_coll: int,
                     n_sample_frames: int, n_per_frame: int) -> dict[str, pd.DataFrame]:
    """Event tables of the store's schema with plausible values (SI units)."""
    cb = pd.DataFrame({
        "step": np.sort(rng.integers(1, n_frames, n_coll)),
        "i": rng.integers(0, 5000, n_coll), "j": rng.integers(5000, 10000, n_coll),
        "cx": rng.uniform(XC - D, XC + D, n_coll), "cy": 5e-4,
        "cz": rng.uniform(0, 2 * D, n_coll), "flags": np.zeros(n_coll, np.int8)})
    ce = pd.DataFrame({"i": cb.i, "j": cb.j, "begin_step": cb.step,
                       "duration": rng.exponential(3e-4, n_coll), "step": cb.step + 30})
    ss = np.repeat(np.arange(0, n_frames, n_frames // n_sample_frames), n_per_frame)
    m = ss.size
    samples = pd.DataFrame({
        "step": ss, "id": np.tile(np.arange(n_per_frame), n_sample_frames),
        "x": rng.uniform(XC - 2 * D, XC + 2 * D, m), "y": 5e-4,
        "z": rng.uniform(-1e-3, 3 * D, m), "vx": rng.normal(0, 0.05, m), "vy": 0.0,
        "vz": rng.normal(-0.3, 0.05, m), "radius": 5e-4})
    n_exit = 20_000
    exits = pd.DataFrame({
        "step": np.sort(rng.integers(0, n_frames, n_exit)), "id": 0,
        "x": rng.uniform(XC - D / 2, XC + D / 2, n_exit), "y": 0.0, "z": -1e-4,
        "vx": 0.0, "vy": 0.0, "vz": rng.normal(-0.3, 0.05, n_exit)})
    flow = pd.DataFrame({"step": [5000, 6000], "kind": ["clog_start", "arch_removal"],
                         "source": "sidecar"})
    frames = pd.DataFrame({"step": np.arange(n_frames, dtype=np.int64)})
    return dict(contact_begin=cb, contact_end=ce, samples=samples, exit=exits, flow=flow,
                frames=frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n_frames, n_coll = 20_000, 1_000_000
    tables = synthetic_tables(rng, n_frames, n_coll, 1000, 2000)
    attrs = {"dt": DT, "dump_interval": 1,
             "geometry": {"outlet_width": D, "outlet_center_x": XC, "base_z": 0.0},
             "material": {"diameter": 1e-3, "density": 2500.0, "friction": 0.5}}
    analyze_tables(tables, attrs)  # warm-up: imports and caches
    best = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        analyze_tables(tables, attrs)
        best = min(best, time.perf_counter() - t0)
    n_samples = len(tables["samples"])
    print(f"analyze_tables: {n_coll:.0e} collisions + {n_samples:.0e} sample rows + "
          f"{n_frames} frames in {best:.2f} s = {n_coll / best:.3g} collisions/s")
    x, z = rng.uniform(0, 0.05, 10**6), rng.uniform(0, 0.05, 10**6)
    t0 = time.perf_counter()
    disk_rectangle_area(x, z, 5e-4, 0.02, 0.03, 0.0, 0.01)
    print(f"disk_rectangle_area: {1e6 / (time.perf_counter() - t0):.3g} disks/s")


if __name__ == "__main__":
    main()
