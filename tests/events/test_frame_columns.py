"""``FRAME_COLUMNS`` holds every column the extractor reads: the events of frames holding
only those columns are those of the full frames, row for row, with each correction."""

from __future__ import annotations

import itertools
import json

import pytest

from collisio.events import FRAME_COLUMNS
from collisio.readers import open_dump, write_dump
from collisio.schema import TABLES
from collisio.store import EventStore
from collisio.workflows.extraction import extract
from tests.datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

pytestmark = pytest.mark.filterwarnings("ignore::collisio.events.guards.DataQualityWarning")


@pytest.fixture(scope="module")
def rounded(tmp_path_factory):
    """300 frames of the D6 run (its 15 columns: type and omega unused) printed at %g."""
    path = tmp_path_factory.mktemp("g") / "traj_g.dump"
    frames = list(itertools.islice(open_dump(str(D6_FLOW_TRAJ)), 300))
    write_dump(path, frames, fmt="%g", columns=open_dump(str(D6_FLOW_TRAJ)).columns)
    return path


def _tables(path, store, columns, correction):
    sidecar = json.loads(D6_FLOW_SIDECAR.read_text())
    with EventStore.open(store, "a") as st:
        extract(open_dump(str(path), columns=columns), st, sidecar=sidecar,
                correction=correction, prefetch=0, background_commits=False)
    st = EventStore.open(store)
    return {t: st.table(t) for t in TABLES}


@pytest.mark.parametrize(("which", "correction"), [("full", "auto"), ("g", "kinematic"),
                                                   ("g", "hysteresis"), ("g", "none")])
def test_the_events_of_the_kept_columns_are_those_of_all(tmp_path, rounded, which,
                                                         correction):
    path = D6_FLOW_TRAJ if which == "full" else rounded
    kept = open_dump(str(path), columns=FRAME_COLUMNS).first()
    assert {"type", "omegax"} <= set(open_dump(str(path)).first().columns)
    assert not {"type", "omegax", "omegay", "omegaz"} & set(kept.columns)
    a = _tables(path, tmp_path / "all", None, correction)
    b = _tables(path, tmp_path / "kept", FRAME_COLUMNS, correction)
    assert len(a["contact_begin"]) > 50 and len(a["contact_end"]) > 50
    for t in TABLES:
        assert a[t].equals(b[t]), t
