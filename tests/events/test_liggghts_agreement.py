"""Contacts rebuilt from positions equal LIGGGHTS's own contact list, in every frame.

The fixtures are real LIGGGHTS 3.8 runs (tests/datafiles.py): the trajectory is
printed at %.15g and the ``dump local`` of ``compute pair/gran/local`` gives
LIGGGHTS's pairs with their overlap ``delta`` and contact point.  Rows are
filtered to pairs whose two grains are in the dumped frame.
"""

from __future__ import annotations

import numpy as np
import pytest
from datafiles import D3_CLOG_CONTACTS, D3_CLOG_TRAJ, D6_FLOW_CONTACTS, D6_FLOW_TRAJ

from collisio.events import find_contacts, pair_keys

CASES = [(D3_CLOG_TRAJ, D3_CLOG_CONTACTS), (D6_FLOW_TRAJ, D6_FLOW_CONTACTS)]


@pytest.mark.parametrize(("traj_path", "local_path"), CASES, ids=["D3_clog", "D6_flow"])
def test_contacts_equal_liggghts_pairs(traj_path, local_path):
    if not (traj_path.exists() and local_path.exists()):
        pytest.skip(f"fixture {traj_path.parent.name} is not built")
    from collisio.readers import open_dump, open_local_dump

    local = iter(open_local_dump(local_path))
    lf = next(local)
    frames = pairs = 0
    worst_overlap = worst_cp = 0.0
    for f in open_dump(traj_path):
        if lf is None:
            break
        if f.step < lf.step:
            continue
        assert f.step == lf.step, f"no trajectory frame at contact step {lf.step}"
        i, j, ov, cp, _ = find_contacts(f.positions, f.radius, f.box, f.periodic)
        keys = pair_keys(f.ids[i], f.ids[j])
        a = lf.columns["id_i"].astype(np.int64)
        b = lf.columns["id_j"].astype(np.int64)
        keep = np.isin(a, f.ids) & np.isin(b, f.ids)
        lk = pair_keys(np.minimum(a, b)[keep], np.maximum(a, b)[keep])
        order = np.argsort(lk)
        np.testing.assert_array_equal(keys, lk[order], err_msg=f"step {f.step}")
        delta = lf.columns["delta"][keep][order]
        lcp = np.column_stack([lf.columns[c][keep][order] for c in ("cp_x", "cp_y", "cp_z")])
        if keys.size:
            worst_overlap = max(worst_overlap, float(np.abs(delta - ov).max()))
            worst_cp = max(worst_cp, float(np.abs(lcp - cp).max()))
        frames += 1
        pairs += keys.size
        lf = next(local, None)
    assert lf is None, "contact frames left without a trajectory frame"
    assert frames > 400 and pairs > 10_000
    assert worst_overlap < 1e-13  # m; measured 5.8e-16
    assert worst_cp < 1e-11  # m; LIGGGHTS prints the contact point at %.10g
