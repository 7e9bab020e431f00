"""Generate large, realistic LIGGGHTS-style dumps for the reader benchmarks.

10,000 monodisperse spheres (d = 1 mm) in a quasi-2D slab 1.1 d deep, packed
on a jittered triangular lattice and moving as a slow granular flow (drift
plus thermal noise), 15 columns as a typical ``dump custom``
(``id type x y z vx vy vz fx fy fz omegax omegay omegaz radius``), ids
shuffled in every frame as LIGGGHTS writes them without ``sort id``.  Written
with ``%g`` (LIGGGHTS's default) and ``%.15g``, plain and gz.

The numbers are synthetic (no contact mechanics): they have the magnitudes and
digit counts of a real silo dump, which is what a parser's speed depends on.

Usage::

    python benchmarks/make_dumps.py [--natoms 10000] [--frames 200] [--out benchmarks/data]
"""

from __future__ import annotations

import argparse
import os
import shutil
import time

import numpy as np

from collisio.readers.frame import Frame
from collisio.readers.writer import write_dump

D = 1e-3  # particle diameter, m
COLUMNS = "id type x y z vx vy vz fx fy fz omegax omegay omegaz radius".split()


def frames(natoms: int, nframes: int, seed: int = 2022, interval: int = 1000):
    """Yield `nframes` synthetic frames of `natoms` particles (SI units)."""
    rng = np.random.default_rng(seed)
    ncol = int(np.ceil(np.sqrt(natoms * 0.5)))
    width = ncol * D
    rows = int(np.ceil(natoms / ncol))
    k = np.arange(natoms)
    x = (k % ncol + 0.5 * ((k // ncol) % 2) + 0.25) * D
    z = (k // ncol) * D * np.sqrt(3) / 2 + 0.5 * D
    y = np.full(natoms, 0.55 * D)
    pos = np.column_stack([x, y, z]) + rng.normal(0, 0.02 * D, (natoms, 3))
    height = rows * D
    box = np.array([[0.0, width], [0.0, 1.1 * D], [-4 * D, height + 2 * D]])
    ids = np.arange(1, natoms + 1, dtype=np.int64)
    dt = 1e-5 * interval
    for f in range(nframes):
        vel = np.column_stack(
            [
                rng.normal(0, 0.01, natoms),
                rng.normal(0, 0.001, natoms),
                -0.05 * (1 + pos[:, 2] / height) + rng.normal(0, 0.01, natoms),
            ]
        )
        pos = pos + vel * dt
        pos[:, 2] = np.where(pos[:, 2] < -4 * D, pos[:, 2] + height, pos[:, 2])
        force = rng.normal(0, 1e-5, (natoms, 3)) + np.array([0.0, 0.0, -1.28e-5])
        omega = rng.normal(0, 5.0, (natoms, 3))
        order = rng.permutation(natoms)
        cols = {
            "id": ids[order],
            "type": np.ones(natoms, dtype=np.int64),
            "x": pos[order, 0],
            "y": pos[order, 1],
            "z": pos[order, 2],
            "vx": vel[order, 0],
            "vy": vel[order, 1],
            "vz": vel[order, 2],
            "fx": force[order, 0],
            "fy": force[order, 1],
            "fz": force[order, 2],
            "omegax": omega[order, 0],
            "omegay": omega[order, 1],
            "omegaz": omega[order, 2],
            "radius": np.full(natoms, D / 2),
        }
        # Frame normally holds sorted ids; the writer writes rows as given, so this
        # unsorted frame reproduces LIGGGHTS's unsorted output.
        yield Frame(
            step=(f + 1) * interval,
            box=box,
            periodic=(False, False, True),
            ids=cols["id"],
            columns=cols,
        )


def gzip_file(src: str, dst: str) -> None:
    """Compress `src` to `dst` with isal at its highest level (gzip-compatible)."""
    from isal import igzip

    with open(src, "rb") as fi, igzip.open(dst, "wb", compresslevel=3) as fo:
        shutil.copyfileobj(fi, fo, 1 << 22)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--natoms", type=int, default=10_000)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "data"))
    ap.add_argument("--tag", default="", help="suffix of the file names")
    ap.add_argument("--no-gz", action="store_true")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name, fmt in (("g", "%g"), ("15g", "%.15g")):
        path = os.path.join(args.out, f"silo_{args.natoms}_{name}{args.tag}.liggghts")
        t0 = time.perf_counter()
        write_dump(path, frames(args.natoms, args.frames), fmt=fmt, columns=COLUMNS)
        t1 = time.perf_counter()
        size = os.path.getsize(path)
        print(f"{path}: {size / 1e6:.1f} MB in {t1 - t0:.1f} s")
        if not args.no_gz:
            gz = path + ".gz"
            gzip_file(path, gz)
            print(f"{gz}: {os.path.getsize(gz) / 1e6:.1f} MB in {time.perf_counter() - t1:.1f} s")


if __name__ == "__main__":
    main()
