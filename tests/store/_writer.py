"""Subprocess for the kill-and-resume test: extract the synthetic gas into a store.

Usage: python _writer.py STORE N_FRAMES SLEEP_PER_FRAME
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/

from events.gas import gas_frames  # noqa: E402

from collisio.workflows.extraction import extract  # noqa: E402

GAS = {"n": 1500, "seed": 7, "interval": 20}
OPTS = {"dt": 1e-5, "geometry": {"base_z": 0.001}, "material": {"density": 2500.0},
        "segment_frames": 6, "sample_every": 5}


def main() -> None:
    store, n_frames, pause = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])

    def progress(done: int, total: int | None) -> None:
        if pause:
            time.sleep(pause)

    extract(gas_frames(n_frames, **GAS), store, progress=progress, **OPTS)


if __name__ == "__main__":
    main()
