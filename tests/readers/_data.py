"""Reference trajectories for the reader tests: known float64 arrays, written out exactly."""

from __future__ import annotations

import numpy as np

from collisio.readers.frame import Frame

COLS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "c_extra")


def reference_frames(
    n_frames: int = 7, seed: int = 0, steps: list[int] | None = None
) -> list[Frame]:
    """Frames sorted by id (the expected reader output), particle count changing.

    Values span many magnitudes (1e-12 .. 1e3), signs and exact zeros.
    """
    rng = np.random.default_rng(seed)
    if steps is None:
        steps = [100 * k for k in range(n_frames - 1)] + [100 * (n_frames - 1) + 200]  # a gap
    frames = []
    for step in steps:
        n = int(rng.integers(5, 40))
        ids = np.sort(rng.choice(200, n, replace=False) + 1).astype(np.int64)
        cols: dict[str, np.ndarray] = {
            "id": ids,
            "type": rng.integers(1, 3, n).astype(np.int64),
        }
        for name in COLS[2:]:
            v = rng.normal(size=n) * 10.0 ** rng.integers(-12, 3, n)
            v[rng.random(n) < 0.1] = 0.0
            cols[name] = v
        cols["radius"] = np.abs(cols["radius"]) + 1e-4
        box = np.array([[-0.01, 0.05], [0.0, 0.0011], [-0.004, 0.1]])
        frames.append(Frame(step, box, (False, False, True), ids, cols))
    return frames


def shuffled(frame: Frame, seed: int) -> Frame:
    """The same frame with its rows in a random order (as LIGGGHTS writes without sort id)."""
    order = np.random.default_rng(seed).permutation(frame.natoms)
    cols = {k: v[order] for k, v in frame.columns.items()}
    return Frame(frame.step, frame.box, frame.periodic, cols["id"], cols, frame.tilt)
