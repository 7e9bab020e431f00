"""Events of the real D = 3 d run against what LIGGGHTS logged (the sidecar's clog log)."""

from __future__ import annotations

import pytest
from datafiles import D3_CLOG_SIDECAR, D3_CLOG_TRAJ

from collisio.sidecar import load_sidecar
from collisio.store import EventStore
from collisio.workflows.extraction import run


@pytest.mark.slow
def test_arch_removal_seen_in_the_trajectory(tmp_path):
    if not D3_CLOG_TRAJ.exists():
        pytest.skip("fixture silo_D3_clog is not built")
    sc = load_sidecar(D3_CLOG_SIDECAR)
    run([D3_CLOG_TRAJ], tmp_path / "s", sidecar=sc)
    st = EventStore.open(tmp_path / "s")
    first, last = st.attrs["first_step"], st.attrs["last_step"]
    clogs = [c for c in sc["clogs"] if first <= c["removed_step"] <= last]
    assert len(clogs) == 1
    removed, n_moved = clogs[0]["removed_step"], clogs[0]["n_moved"]
    flow = st.table("flow")
    side = flow[flow.source == "sidecar"]
    assert side[["step", "kind"]].values.tolist() == [
        [removed, "clog_start"], [removed, "arch_removal"], [removed, "clog_end"]]
    traj = flow[flow.source == "trajectory"]
    # the deck mirrors the arch below the base between removed_step and removed_step + 1
    assert traj[traj.kind == "arch_removal"].step.tolist() == [removed + 1]
    assert traj[traj.kind == "clog_end"].step.tolist() == [removed + 1]
    exits = st.table("exit")
    assert (exits.step == removed + 1).sum() == n_moved
    assert (exits.z < sc["geometry"]["base_z"]).all()
    # a clog start precedes the removal (the outlet region is at rest before it)
    starts = traj[traj.kind == "clog_start"].step
    assert len(starts) == 1 and starts.iloc[0] <= removed
