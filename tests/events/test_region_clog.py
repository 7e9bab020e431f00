"""Clogs on a real every-step LIGGGHTS region dump, with and without the run's sidecar.

The D = 3 d fixture is a region dump (``dump_modify region``) of a real run of the bundled
deck whose recorded stretch holds a clog detected at step 162000 and its arch removed between
162000 and 162001 (``clogs.txt``, the deck's own log).  Without the sidecar the clog must be
found in the trajectory and end at the removal step, so that the collisions counted by the
paper's rule ("from one removal to the next detection") agree with the count made with the
deck's clog log.  A second copy of the same frames, cut at z >= base - d/2 (a record region
that does not reach the mirrored arch, so the arch grains vanish instead of crossing the
outlet plane), checks the other removal signature.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from collisio.observables import analyze
from collisio.readers import open_dump, write_dump
from collisio.store import EventStore
from collisio.workflows.extraction import run
from tests.datafiles import D3_CLOG_LOG, D3_CLOG_TRAJ

GEOMETRY = {"outlet_width": 0.003, "outlet_center_x": 0.01, "base_z": 0.0}
MATERIAL = {"diameter": 0.001, "density": 2500.0}


def _removal_step() -> int:
    """The step of the frame after the deck removed the arch (clogs.txt: detected_step + 1)."""
    rows = np.loadtxt(D3_CLOG_LOG, comments="#", ndmin=2)
    steps = open_dump([str(D3_CLOG_TRAJ)]).steps
    inside = [int(s) for s in rows[:, 0] if steps[0] <= s < steps[-1]]
    assert inside == [162000]
    return inside[0] + 1


def _flow(store_dir: Path, source: str):
    with EventStore.open(store_dir) as st:
        flow = st.table("flow")
    return flow[flow["source"].astype(str) == source]


def _count(store_dir: Path, source: str | None = None) -> tuple[int, float]:
    """Collisions in the D x D window by the paper's rule, and the flowing time (s), with the
    clogs of one source."""
    with EventStore.open(store_dir) as st:
        tables = {name: st.table(name) for name in
                  ("contact_begin", "contact_end", "exit", "flow", "frames", "samples")}
        attrs = st.attrs
    if source is not None:
        flow = tables["flow"]
        tables["flow"] = flow[flow["source"].astype(str) == source].reset_index(drop=True)
    from collisio.observables import analyze_tables

    ds = analyze_tables(tables, attrs, **GEOMETRY, **MATERIAL, dt=1e-5)
    return int(ds["collisions_in_window"]), float(ds["flowing_time_s"])


@pytest.fixture(scope="module")
def stores(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Event stores of the fixture with its sidecar, without it, and of the cut copy."""
    root = tmp_path_factory.mktemp("region_clog")
    plain = root / "no_sidecar"
    plain.mkdir()
    shutil.copy(D3_CLOG_TRAJ, plain / "traj.dump.gz")
    cut = root / "cut"
    cut.mkdir()

    def above(frames):
        for f in frames:
            keep = f.columns["z"] >= GEOMETRY["base_z"] - 0.5 * MATERIAL["diameter"]
            yield dataclasses.replace(f, ids=f.ids[keep],
                                      columns={k: v[keep] for k, v in f.columns.items()})

    write_dump(cut / "traj.dump.gz", above(open_dump([str(D3_CLOG_TRAJ)])), "%.15g",
               columns=["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"])
    out = {}
    run([D3_CLOG_TRAJ], root / "store_with_sidecar")
    out["with_sidecar"] = root / "store_with_sidecar"
    for name, folder in (("no_sidecar", plain), ("cut", cut)):
        assert not (folder / "run.json").exists()
        run([folder / "traj.dump.gz"], root / f"store_{name}", dt=1e-5, geometry=GEOMETRY,
            material=MATERIAL)
        out[name] = root / f"store_{name}"
    return out


@pytest.mark.parametrize("name", ["no_sidecar", "cut"])
def test_clog_ends_at_the_removal_found_in_the_trajectory(stores, name):
    flow = _flow(stores[name], "trajectory")
    kinds = list(zip(flow["step"].astype(int), flow["kind"].astype(str), strict=True))
    removal = _removal_step()
    # one clog (the outlet region is at rest from the first frame), ended at the removal
    assert kinds == [(157500, "clog_start"), (removal, "arch_removal"), (removal, "clog_end")]


def test_cut_copy_really_loses_the_arch_grains(stores):
    # the removed grains vanish from the cut copy: no exit marks the removal there
    with EventStore.open(stores["cut"]) as st:
        exits = st.table("exit")
    assert not (exits["step"] == _removal_step()).any()
    with EventStore.open(stores["no_sidecar"]) as st:
        exits = st.table("exit")
    assert int((exits["step"] == _removal_step()).sum()) == 4  # clogs.txt: n_moved = 4


def test_counts_without_sidecar_match_the_decks_clog_log(stores):
    reference, _ = _count(stores["with_sidecar"], "sidecar")
    last = int(open_dump([str(D3_CLOG_TRAJ)]).steps[-1])
    assert reference > 30  # the record holds real flow after the removal
    for name in ("no_sidecar", "cut"):
        n, t_flow = _count(stores[name])
        assert abs(n - reference) <= 2, (name, n, reference)
        # the outlet region is at rest from the first frame, so the flow runs from the
        # removal to the end of the record (not from ~250 steps after the removal)
        assert t_flow == pytest.approx((last - _removal_step()) * 1e-5, abs=1e-9), name
    # with the sidecar, both sources merged, the count is the reference's too
    with EventStore.open(stores["with_sidecar"]) as st:
        merged = int(analyze(st)["collisions_in_window"])
    assert abs(merged - reference) <= 2
