"""The extraction in blocks (small frames) equals the extraction frame by frame.

A trajectory of small frames is read in blocks (``DumpTrajectory.iter_blocks``)
and processed a block at a time (``EventExtractor.process_block``); the store
must be the one of the frame-by-frame pass, row for row and segment for segment
(the frame and grain rules cut after the same frames), and an interrupted pass
resumes to it.  Only the byte rule is coarser: checked every BLOCK_CHECK_FRAMES
frames of a segment.
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import pytest

from collisio.events.extractor import EventExtractor
from collisio.schema import TABLES
from collisio.store import EventStore
from collisio.workflows.extraction import BLOCK_CHECK_FRAMES, run

pytestmark = pytest.mark.filterwarnings("ignore::collisio.events.guards.DataQualityWarning")

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
FLOW = FIXTURES / "silo_D6_flow"  # 1501 frames of 68-74 grains
CLOG = FIXTURES / "silo_D3_clog"  # 8501 frames of 19-29 grains, clogs
SERIAL = {"threads": 1, "prefetch": 0, "background_commits": False}


def _run(run_dir: Path, store: Path, **kw) -> EventStore:
    run([run_dir / "traj.dump.gz"], store, sidecar=run_dir / "run.json", **SERIAL, **kw)
    return EventStore.open(store)


def _same_store(a: EventStore, b: EventStore) -> None:
    assert [(s["first_step"], s["last_step"], s["n_frames"], s["rows"]) for s in a.segments] \
        == [(s["first_step"], s["last_step"], s["n_frames"], s["rows"]) for s in b.segments]
    for t in TABLES:
        ta, tb = a.table(t), b.table(t)
        assert len(ta) == len(tb), t
        assert ta.equals(tb), t


@pytest.mark.parametrize("rule", [{}, {"segment_frames": 333}, {"segment_grains": 20_000}])
def test_blocks_give_the_frame_by_frame_store(tmp_path, rule):
    calls = []
    real = EventExtractor.process_block

    def counted(self, block):
        calls.append(block.n_frames)
        return real(self, block)

    with mock.patch.object(EventExtractor, "process_block", counted):
        blocks = _run(FLOW, tmp_path / "b", **rule)
    frames = _run(FLOW, tmp_path / "f", blocks=False, **rule)
    _same_store(blocks, frames)
    assert sum(calls) == 1501  # every frame in blocks (the two first ones too)
    assert max(calls) <= BLOCK_CHECK_FRAMES
    if rule:
        assert len(blocks.segments) > 1


def test_clogged_run_in_blocks(tmp_path):
    blocks = _run(CLOG, tmp_path / "b")
    frames = _run(CLOG, tmp_path / "f", blocks=False)
    _same_store(blocks, frames)
    assert len(blocks.table("flow")) > 0  # the fixture's clogs are in the store


def test_byte_rule_is_checked_every_block_check(tmp_path):
    st = _run(FLOW, tmp_path / "b", segment_bytes=1)
    n = 1501 // BLOCK_CHECK_FRAMES
    assert [s["n_frames"] for s in st.segments] == [BLOCK_CHECK_FRAMES] * n + [
        1501 - n * BLOCK_CHECK_FRAMES]
    fr = _run(FLOW, tmp_path / "f", blocks=False)  # the tables do not depend on the cuts
    for t in TABLES:
        assert st.table(t).equals(fr.table(t)), t


def test_interrupted_block_pass_resumes_to_the_same_store(tmp_path):
    def stop(done, total):
        if done >= 1000:
            raise KeyboardInterrupt

    path = tmp_path / "r"
    with pytest.raises(KeyboardInterrupt):
        _run(FLOW, path, segment_frames=250, progress=stop)
    # the 4th segment is committed before progress is told of its last frame
    assert [s["n_frames"] for s in EventStore.open(path).segments] == [250] * 4
    _same_store(_run(FLOW, path, segment_frames=250),
                _run(FLOW, tmp_path / "whole", segment_frames=250, blocks=False))


def test_a_damaged_file_keeps_the_segments_before_it(tmp_path):
    """A damaged frame in a series of one-frame files: the pass in blocks commits the
    segments before it, as frame by frame does (the blocks held back to be joined are
    processed before the error is raised), and raises the same error."""
    from collisio.errors import DumpFormatError
    from collisio.readers import open_dump, write_dump

    frames = list(open_dump(FLOW / "traj.dump.gz"))[:200]
    paths = []
    for f in frames:
        paths.append(tmp_path / f"dump{f.step}.liggghts")
        write_dump(paths[-1], [f], "%.15g")
    text = paths[120].read_text().splitlines(keepends=True)
    text[12] = text[12].replace(" ", " 1x ", 1)
    paths[120].write_text("".join(text))
    got = {}
    for blocks in (True, False):
        store = tmp_path / f"s{blocks}"
        with pytest.raises(DumpFormatError) as err:
            run(paths, store, sidecar=FLOW / "run.json", segment_frames=50, blocks=blocks,
                **SERIAL)
        with EventStore.open(store) as st:
            got[blocks] = ([s["n_frames"] for s in st.segments], st.checkpoint()["last_step"],
                           str(err.value))
    assert got[True] == got[False]
    assert got[True][0] == [50, 50] and str(paths[120]) in got[True][2]


def test_buffered_samples_do_not_hold_the_blocks():
    """The samples of a block's frames are copies: a view would keep the reader's whole
    block arrays alive until the segment is committed (memory growing with the segment)."""
    import numpy as np

    from collisio.events.extractor import ExtractorConfig
    from collisio.readers import open_dump

    ex = EventExtractor(ExtractorConfig(dt=1e-5, dump_interval=1, radius=0.0005,
                                        sample_every=10))
    blocks = list(open_dump(FLOW / "traj.dump.gz").iter_blocks(max_frames=100))
    for b in blocks[:3]:
        ex.process_block(b)
    samples = ex._buf["samples"]
    assert len(samples) == 30
    for part in samples:
        for col in part.values():
            assert not any(np.shares_memory(col, arr) for b in blocks[:3]
                           for arr in (b.ids, *b.columns.values()))
