"""A compressed dump cut off mid-stream (a run killed while compressing) keeps its frames."""

from __future__ import annotations

import numpy as np
import pytest

from collisio.readers import DumpWarning, open_dump, write_dump
from collisio.readers.frame import Frame


def _frames(n: int) -> list[Frame]:
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        ids = np.arange(1, 201, dtype=np.int64)
        cols = {"id": ids, "type": np.ones(200, dtype=np.int64),
                **{c: rng.uniform(0, 0.02, 200) for c in ("x", "y", "z", "vx", "vy", "vz")},
                "radius": np.full(200, 5e-4)}
        box = np.array([[0.0, 0.02], [0.0, 0.02], [0.0, 0.02]])
        out.append(Frame(step=1000 + k, box=box, periodic=(False, False, True), ids=ids,
                         columns=cols))
    return out


@pytest.mark.parametrize("suffix", [".gz", ".bz2", ".xz"])
@pytest.mark.parametrize("threads", [1, 2])
def test_cut_stream_warns_and_keeps_a_prefix(tmp_path, suffix, threads):
    full = tmp_path / f"full.dump{suffix}"
    write_dump(full, _frames(60), fmt="%.15g")
    data = full.read_bytes()
    cut = tmp_path / f"cut.dump{suffix}"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    whole = list(open_dump(full))
    with pytest.warns(DumpWarning) as rec:
        got = list(open_dump(cut, threads=threads).iter_frames(threads=threads))
    messages = [str(w.message) for w in rec]
    assert any(str(cut) in m and "ends early" in m for m in messages)
    assert any("is truncated" in m and "complete frames before it are kept" in m
               for m in messages)
    # the data before the cut is salvaged: 60 % of the stream holds more than half the frames
    assert 30 <= len(got) < 60
    for a, b in zip(got, whole, strict=False):
        assert a.step == b.step
        np.testing.assert_array_equal(a.positions, b.positions)
