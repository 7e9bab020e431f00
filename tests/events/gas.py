"""A deterministic synthetic "granular gas" of hand-built frames for event tests.

Spheres move ballistically with constant velocities inside a box that is
periodic along z, so pairs touch, overlap and separate: enough events to test
the extractor and the store without a simulation.  Not physics: nothing here
is a result.
"""

from __future__ import annotations

import numpy as np

from collisio.readers.frame import Frame

BOX = np.array([[0.0, 0.02], [0.0, 0.02], [0.0, 0.02]])


def gas_frames(n_frames: int, n: int = 300, seed: int = 1, digits: int | None = None,
               interval: int = 1, radius: float = 0.0005):
    """Frames at steps 0, interval, 2*interval, ...; positions rounded to ``digits`` if given."""
    rng = np.random.default_rng(seed)
    x0 = rng.random((n, 3)) * (BOX[:, 1] - BOX[:, 0]) * 0.9 + 0.001
    v = rng.normal(0.0, 0.2, (n, 3))
    ids = np.arange(1, n + 1, dtype=np.int64)
    dt = 1e-5
    out = []
    for k in range(n_frames):
        step = k * interval
        t = step * dt
        x = x0 + v * t
        # reflect on the non-periodic x and y walls, wrap on z
        for a in (0, 1):
            lo, hi = BOX[a]
            span = hi - lo
            u = np.mod(x[:, a] - lo, 2 * span)
            x[:, a] = lo + np.where(u > span, 2 * span - u, u)
        x[:, 2] = BOX[2, 0] + np.mod(x[:, 2] - BOX[2, 0], BOX[2, 1] - BOX[2, 0])
        if digits is not None:
            x = np.array([[float(f"{c:.{digits}g}") for c in row] for row in x])
        out.append(Frame(step=step, box=BOX, periodic=(False, False, True), ids=ids,
                         columns={"x": x[:, 0], "y": x[:, 1], "z": x[:, 2],
                                  "vx": v[:, 0].copy(), "vy": v[:, 1].copy(),
                                  "vz": v[:, 2].copy(), "radius": np.full(n, radius)},
                         source="gas", precision=digits if digits is not None else 17))
    return out
