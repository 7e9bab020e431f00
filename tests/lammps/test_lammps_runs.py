"""Real LAMMPS runs (PyPI ``lammps[mpi]``) at test time.

* The vibrated bed (``fixtures/lammps_bed/in.bed``, 192 beads, 2000 steps dumped every
  step at ``%.17g``, about 3 s of LAMMPS) beside LAMMPS's own contact record, ``pair_style
  tracker ... finite`` through ``hybrid/overlay``.  The tracker marks a pair in contact at
  step n when ``|x_i - x_j|^2 < (r_i + r_j)^2`` on the positions of step n (those of the
  dump), and records the first step in contact (``time/created``, a step number) and the
  first step out of contact (``time/broken``).  collisio's ``contact_end`` rows carry the
  same two steps (``begin_step``, ``step``), so they must agree pair for pair and step for
  step, with no tolerance.  The box is closed (``f f f``) and LAMMPS runs on one process:
  there are no ghost atoms, so no periodic image can round differently from collisio's
  minimum image.
* The feature deck (``fixtures/lammps_features/in.features``): rerun, it writes the same
  bytes as the committed dumps.
"""

from __future__ import annotations

import numpy as np
import pytest
from datafiles import LAMMPS_BED_DECK, LAMMPS_FEATURES

from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.readers import open_dump, open_local_dump

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bed(run_lammps, tmp_path_factory):
    work = tmp_path_factory.mktemp("lammps_bed")
    run_lammps(LAMMPS_BED_DECK, work)
    return work


def _tracker(path) -> set[tuple[int, int, int, int]]:
    out = set()
    for f in open_local_dump(str(path), names=("id1", "id2", "created", "broken")):
        c = f.columns
        for a, b, s, e in zip(c["id1"], c["id2"], c["created"], c["broken"], strict=True):
            assert s == int(s) and e == int(e)
            out.add((int(min(a, b)), int(max(a, b)), int(s), int(e)))
    return out


def test_contacts_begin_and_end_as_lammps_records_them(bed):
    traj = open_dump(str(bed / "traj.dump"))
    assert traj.units == "si" and len(traj) == 2001 and traj.precision == 17
    first = traj.first()
    assert first.time == 0.0 and traj[1].time == 2e-5  # ITEM: TIME: dt = 2e-5 s
    ex = EventExtractor(ExtractorConfig(dt=2e-5, dump_interval=1, sample_every=0,
                                        correction="none"))
    for frame in traj:
        ex.process(frame)
    tables = ex.flush()
    ends = tables["contact_end"]
    ours = set(zip(ends["i"].tolist(), ends["j"].tolist(), ends["begin_step"].tolist(),
                   ends["step"].tolist(), strict=True))
    lammps = _tracker(bed / "tracker.dump")
    # contacts open at step 0 have no begin in collisio (-1); the lattice start has none
    assert not any(s == 0 for _, _, s, _ in lammps)
    assert len(lammps) > 1000  # a vibrated bed collides a lot
    assert ours == lammps
    # the begins too: each recorded contact began at its created step
    begins = set(zip(tables["contact_begin"]["i"].tolist(), tables["contact_begin"]["j"].tolist(),
                     tables["contact_begin"]["step"].tolist(), strict=True))
    assert {(i, j, s) for i, j, s, _ in lammps} <= begins
    # the begins without an end are the contacts still open at the last step (never
    # reported by the tracker): check them by brute force on the last frame
    open_pairs = begins - {(i, j, s) for i, j, s, _ in lammps}
    last = traj[len(traj) - 1]
    pos, rad, ids = last.positions, last.radius, last.ids
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1)
    touch = d2 < (rad[:, None] + rad[None, :]) ** 2
    iu = np.triu_indices(len(ids), 1)
    want = {(int(ids[a]), int(ids[b])) for a, b in zip(*iu, strict=True) if touch[a, b]}
    assert {(i, j) for i, j, _ in open_pairs} == want


def test_the_feature_deck_writes_the_committed_dumps(run_lammps, tmp_path):
    run_lammps(LAMMPS_FEATURES / "in.features", tmp_path)
    dumps = sorted(p.name for p in LAMMPS_FEATURES.glob("*.dump"))
    assert len(dumps) == 10
    for name in dumps:
        assert (tmp_path / name).read_bytes() == (LAMMPS_FEATURES / name).read_bytes(), name


def test_window_box_on_the_bed_without_an_outlet(bed, tmp_path, capsys):
    """A 3D box over the bed's lower half: collisions, phi (a volume fraction), Gamma*,
    temperature and lags; the outlet-only values are null, not errors."""
    import json

    from collisio.cli.main import main
    from collisio.store import EventStore

    out = tmp_path / "o"
    code = main(["-q", "analyze", str(bed / "traj.dump"), "-o", str(out), "--dt", "2e-5",
                 "--density", "2500", "--window-box", "0:0.02,0:0.02,0:0.01",
                 "--sample-every", "10", "--correction", "none", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("v_c_m_per_s", "v_c_m_per_s_stderr", "n_clogs", "flow_rate_per_s",
                "flow_rate_per_s_stderr"):
        assert data[key] is None, key
    assert data["flowing_time_s"] == pytest.approx(2000 * 2e-5)  # no clog without an outlet
    # the count, against the stored begins by brute force (contact point in the box)
    with EventStore.open(out / "events") as st:
        b = st.table("contact_begin")
    inside = ((b["cx"] > 0) & (b["cx"] < 0.02) & (b["cy"] >= 0) & (b["cy"] < 0.02)
              & (b["cz"] >= 0) & (b["cz"] < 0.01))
    assert data["collisions_in_window"] == int(inside.sum()) > 500
    assert data["gamma_per_s"] == pytest.approx(data["collisions_in_window"] / 0.04)
    # phi: a volume fraction, close to (beads with their centre inside) x v / V
    traj = open_dump(str(bed / "traj.dump"))
    v = 4 / 3 * np.pi * 0.001**3
    est = np.mean([np.sum(f.positions[:, 2] < 0.01) * v / (0.02 * 0.02 * 0.01)
                   for f in traj[::10]])
    assert 0.02 < data["phi"] < 0.64 and data["phi"] == pytest.approx(est, rel=0.15)
    assert data["gamma_star_per_s_mm2"] == pytest.approx(
        data["gamma_per_s"] / (data["phi"] * 20 * 20 * 10), rel=1e-12)  # per mm^3 in 3D
    assert data["granular_temperature"] > 0 and data["mean_time_lag_s"] > 0
