"""Contact search and contact-set diffs on 10,000-particle frames, against peers, in one run.

Frames: ``benchmarks/make_dumps.frames`` (10,000 spheres, d = 1 mm, a jittered
triangular packing in a 1.1 d slab, periodic along z), re-sorted by id as
collisio's Frame requires.  Every method gets the same positions and the same
radius; all times are wall-clock minima over repeats, on one core.

Methods (particle-frames/s = particles x frames / s):

* ``collisio``: :func:`collisio.events.find_contacts` (cell list, numba, one
  core; the slab is thinner than two cut-offs, so the grid has one layer along
  y and the quasi-2D search runs, a work-array ``ContactWorkspace`` reused across frames as the
  extractor does) -> sorted (i, j) + overlap + contact point + normal, then the
  int64 pair keys (:func:`collisio.events.kernels.row_pair_keys`), as fresh
  arrays and as views into a ``ContactWorkspace(views=True)`` (no fresh
  arrays, no page faults); and the same with ``geometry=False`` (sorted pairs
  + overlaps + keys, what the extractor computes for every contact; it gets
  the contact point and normal of the new contacts only), fresh and as views
  (as the extractor runs it).
* ``cKDTree``: ``scipy.spatial.cKDTree(pos, boxsize=...)`` build +
  ``query_pairs(2R, output_type="ndarray")`` -> unsorted pairs, nothing else.
* ``OVITO``: ``CutoffNeighborFinder(2R, data)`` build + ``find_all()`` ->
  both directions of each pair, nothing else.

The peers' numbers therefore exclude the sorting and the overlap / contact
point that collisio's includes; ratios are conservative for collisio.

Diffs: begins and ends between consecutive frames' sorted key arrays,
:func:`collisio.events.match_sorted` (one merge) against
``np.isin(cur, prev)`` + ``np.isin(prev, cur)``.

Usage::

    python benchmarks/bench_contacts.py [--natoms 10000] [--frames 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_dumps import frames as synthetic_frames  # noqa: E402

from collisio.events import find_contacts, match_sorted, pair_keys  # noqa: E402
from collisio.events.kernels import ContactWorkspace, row_pair_keys  # noqa: E402


def load(natoms: int, nframes: int, interval: int):
    out = []
    for f in synthetic_frames(natoms, nframes, interval=interval):
        order = np.argsort(f.ids)
        pos = np.column_stack([f.columns[c][order] for c in ("x", "y", "z")])
        out.append((f.ids[order], pos, f.columns["radius"][order], f.box, f.periodic))
    return out


def best(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--natoms", type=int, default=10_000)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=7, help="interleaved rounds")
    ap.add_argument("--interval", type=int, default=20,
                    help="steps between frames in the synthetic flow (changes the diffs)")
    args = ap.parse_args(argv)
    data = load(args.natoms, args.frames, args.interval)
    radius = float(data[0][2][0])
    n_pf = args.natoms * args.frames

    # warm-up (compilation is not timed)
    ids, pos, rad, box, per = data[0]
    find_contacts(pos, rad, box, per)

    def collisio_run(geometry: bool, views: bool):
        """find_contacts + pair keys over every frame, with one workspace reused (as the
        extractor does); ``views=True`` leaves the results in the workspace (its path)."""
        ws = ContactWorkspace(views=views)

        def run():
            for ids, pos, rad, box, per in data:
                i, j, *_ = find_contacts(pos, rad, box, per, geometry=geometry, workspace=ws)
                row_pair_keys(ids, i, j)
        return run

    methods = {"collisio find_contacts": collisio_run(True, False),
               "collisio find_contacts, views": collisio_run(True, True),
               "collisio, pairs + overlap only": collisio_run(False, False),
               "collisio, pairs only, views": collisio_run(False, True)}
    counts = [len(find_contacts(p, r, b, q)[0]) for _, p, r, b, q in data]

    from scipy.spatial import cKDTree

    def run_ckdtree():
        for _, pos, _, box, per in data:
            lo = box[:, 0]
            size = np.where(per, box[:, 1] - box[:, 0], 0.0)
            # non-periodic axes: a box larger than twice the extent (no wrap)
            ext = pos.max(0) - lo
            size = np.where(per, size, 3 * np.maximum(ext, 1e-3) + 1.0)
            tree = cKDTree(np.mod(pos - lo, size), boxsize=size)
            tree.query_pairs(2 * radius, output_type="ndarray")

    methods["scipy cKDTree query_pairs"] = run_ckdtree

    try:
        from ovito.data import CutoffNeighborFinder, DataCollection
    except ImportError:  # pragma: no cover - optional peer
        CutoffNeighborFinder = None
    if CutoffNeighborFinder is not None:
        colls = []
        for _, pos, _, box, per in data:
            dc = DataCollection()
            m = np.zeros((3, 4))
            m[:, :3] = np.diag(box[:, 1] - box[:, 0])
            m[:, 3] = box[:, 0]
            dc.create_cell(m, pbc=tuple(bool(p) for p in per))
            parts = dc.create_particles(count=pos.shape[0])
            parts.create_property("Position", data=pos)
            colls.append(dc)

        def run_ovito():
            for dc in colls:
                CutoffNeighborFinder(2 * radius, dc).find_all()

        methods["OVITO CutoffNeighborFinder"] = run_ovito

    # Interleaved rounds: every method runs once per round, the best round counts, so
    # that a burst of load from other jobs does not favour one method.
    times = {name: [] for name in methods}
    for _ in range(args.repeat):
        for name, fn in methods.items():
            times[name].append(best(fn, 1))
    results = {name: n_pf / min(ts) for name, ts in times.items()}

    # ---- diffs
    keys = []
    for ids, pos, rad, box, per in data:
        i, j, *_ = find_contacts(pos, rad, box, per)
        keys.append(pair_keys(ids[i], ids[j]))
    match_sorted(keys[0], keys[1])
    pairs = list(zip(keys[:-1], keys[1:], strict=True))

    def diff_merge():
        for a, b in pairs:
            match_sorted(a, b)

    def diff_isin():
        for a, b in pairs:
            np.isin(b, a)
            np.isin(a, b)

    t_merge = best(diff_merge, args.repeat * 3)
    t_isin = best(diff_isin, args.repeat * 3)
    changed = [int((~match_sorted(a, b)[1]).sum() + (match_sorted(a, b)[0] < 0).sum())
               for a, b in pairs]

    ours = results["collisio find_contacts"]
    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores; other jobs slow every method)")
    print(f"contacts: {args.natoms} particles x {args.frames} frames, "
          f"{np.mean(counts):.0f} contacts/frame")
    lean = results["collisio, pairs + overlap only"]
    print(f"  {'method':32s} {'particle-frames/s':>17s} {'us/frame':>9s}   full / this"
          "   pairs-only / this")
    for name, rate in results.items():
        print(f"  {name:32s} {rate:17.3e} {args.natoms / rate * 1e6:9.1f}   {ours / rate:11.2f}"
              f"   {lean / rate:17.2f}")
    print(f"diffs: {len(pairs)} frame pairs, {np.mean([len(k) for k in keys]):.0f} keys, "
          f"{np.mean(changed):.0f} begins+ends per pair")
    print(f"  collisio match_sorted  {t_merge / len(pairs) * 1e6:8.1f} us/diff")
    print(f"  np.isin x2             {t_isin / len(pairs) * 1e6:8.1f} us/diff"
          f"   np.isin / match_sorted = {t_isin / t_merge:5.2f}")


if __name__ == "__main__":
    main()
