"""Exact event counts on hand-built frame sequences."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from collisio.errors import DumpFormatError, ParameterError
from collisio.events import DataQualityWarning, hertz_contact_time
from collisio.events.guards import check_dump_interval, missed_fraction
from collisio.readers.frame import Frame
from collisio.store import EventStore
from collisio.workflows.extraction import extract

R = 0.0005
BOX = np.array([[0.0, 0.01], [0.0, 0.01], [-0.002, 0.01]])


def frame(step, ids, xyz, v=None, periodic=(False, False, False), precision=17, box=BOX):
    xyz = np.asarray(xyz, float).reshape(-1, 3)
    v = np.zeros_like(xyz) if v is None else np.asarray(v, float).reshape(-1, 3)
    return Frame(step=step, box=box, periodic=periodic, ids=np.asarray(ids, np.int64),
                 columns={"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "vx": v[:, 0],
                          "vy": v[:, 1], "vz": v[:, 2], "radius": np.full(len(xyz), R)},
                 source="hand", precision=precision)


def run(frames, tmp_path, **kw):
    kw.setdefault("dt", 1e-5)
    kw.setdefault("geometry", {"base_z": 0.0})
    kw.setdefault("material", {"density": 2500.0})
    path = tmp_path / "store"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        extract(frames, path, **kw)
    return EventStore.open(path)


def pair_frames(xs, steps=None, v=(-1.0, 0, 0)):
    steps = range(len(xs)) if steps is None else steps
    return [frame(s, [1, 2], [[0.002, 0.005, 0.005], [x, 0.005, 0.005]],
                  v=[[0, 0, 0], list(v)]) for s, x in zip(steps, xs, strict=True)]


def test_approach_touch_separate(tmp_path):
    st = run(pair_frames([0.0035, 0.00295, 0.0029, 0.0031, 0.0035]), tmp_path)
    b, e = st.table("contact_begin"), st.table("contact_end")
    assert len(b) == 1 and len(e) == 1
    assert b.loc[0, ["step", "i", "j", "flags"]].tolist() == [1, 1, 2, 0]
    assert b.loc[0, "overlap"] == pytest.approx(5e-5, abs=1e-15)
    assert b.loc[0, "cx"] == pytest.approx(0.002475, abs=1e-15)
    assert b.loc[0, "vn"] == 1.0  # j moves towards i at 1 m/s
    assert e.loc[0, ["step", "begin_step", "flags"]].tolist() == [3, 1, 0]
    assert e.loc[0, "duration"] == pytest.approx(2e-5, rel=1e-12)
    assert e.loc[0, "peak_overlap"] == pytest.approx(1e-4, abs=1e-15)
    assert st.table("frames")["ncontacts"].tolist() == [0, 1, 1, 0, 0]


def test_graze_one_frame_and_near_miss(tmp_path):
    # j passes i along y; closest distance 0.99 mm for one frame -> one collision
    ys = [0.007, 0.006, 0.005, 0.004, 0.003]
    fr = [frame(k, [1, 2], [[0.002, 0.005, 0.005], [0.00299, y, 0.005]]) for k, y in enumerate(ys)]
    st = run(fr, tmp_path / "a")
    assert len(st.table("contact_begin")) == 1
    e = st.table("contact_end")
    assert e[["step", "begin_step"]].values.tolist() == [[3, 2]]
    assert e.loc[0, "peak_overlap"] == pytest.approx(1e-5, abs=1e-15)
    # closest distance 1.01 mm: no collision
    fr = [frame(k, [1, 2], [[0.002, 0.005, 0.005], [0.00301, y, 0.005]]) for k, y in enumerate(ys)]
    st = run(fr, tmp_path / "b")
    assert len(st.table("contact_begin")) == 0 and len(st.table("contact_end")) == 0


def test_contact_across_periodic_wrap(tmp_path):
    box = np.array([[0.0, 0.01], [0.0, 0.01], [0.0, 0.01]])
    zs = [0.0090, 0.0094, 0.0096, 0.0094, 0.0090]  # particle 2 vs particle 1 at z=0.0002
    fr = [frame(k, [1, 2], [[0.005, 0.005, 0.0002], [0.005, 0.005, z]], box=box,
                periodic=(False, False, True)) for k, z in enumerate(zs)]
    st = run(fr, tmp_path / "p", geometry={})
    b = st.table("contact_begin")
    assert b[["step", "i", "j"]].values.tolist() == [[1, 1, 2]]
    assert b.loc[0, "overlap"] == pytest.approx(2e-4, abs=1e-15)
    assert b.loc[0, "cz"] == pytest.approx(0.0098, abs=1e-15)
    assert st.table("contact_end")[["step", "begin_step"]].values.tolist() == [[4, 1]]
    st = run([frame(f.step, f.ids, f.positions, box=box) for f in fr], tmp_path / "np",
             geometry={})
    assert len(st.table("contact_begin")) == 0


def test_particle_enters_and_leaves_in_contact(tmp_path):
    a = [0.002, 0.005, 0.005]
    b = [0.0029, 0.005, 0.005]
    fr = [frame(0, [1], [a]), frame(1, [1, 2], [a, b]), frame(2, [1, 2], [a, b]),
          frame(3, [1], [a]), frame(4, [1], [a])]
    st = run(fr, tmp_path)
    bg, en = st.table("contact_begin"), st.table("contact_end")
    assert bg[["step", "i", "j", "flags"]].values.tolist() == [[1, 1, 2, 2]]
    assert en[["step", "begin_step", "flags"]].values.tolist() == [[3, 1, 2]]
    assert st.table("frames")["natoms"].tolist() == [1, 2, 2, 1, 1]


def test_gap_in_steps(tmp_path):
    xs = [0.0035, 0.0034, 0.0033, 0.0029, 0.0029, 0.0035, 0.0035]
    steps = [0, 1, 2, 5, 6, 7, 9]
    st = run(pair_frames(xs, steps), tmp_path, dump_interval=1)
    assert st.table("frames")["gap"].tolist() == [0, 0, 0, 1, 0, 0, 1]
    assert st.table("contact_begin")[["step", "flags"]].values.tolist() == [[5, 1]]
    assert st.table("contact_end")[["step", "flags"]].values.tolist() == [[7, 0]]
    assert st.attrs["dump_interval"] == 1


def test_dump_interval_inferred_then_gap(tmp_path):
    st = run(pair_frames([0.0035] * 4, [0, 10, 20, 40]), tmp_path)
    assert st.attrs["dump_interval"] == 10
    assert st.table("frames")["gap"].tolist() == [0, 0, 0, 1]


def test_contacts_open_at_first_frame(tmp_path):
    st = run(pair_frames([0.0029, 0.0029, 0.0035]), tmp_path)
    assert len(st.table("contact_begin")) == 0
    e = st.table("contact_end")
    assert e[["step", "begin_step", "flags"]].values.tolist() == [[2, -1, 4]]
    assert np.isnan(e.loc[0, "duration"])


def test_exit_below_outlet_plane(tmp_path):
    zs = [0.002, 0.0005, -0.0001, -0.001]
    fr = [frame(k, [1, 2], [[0.005, 0.005, z], [0.008, 0.005, 0.008]], v=[[0, 0, -0.5], [0, 0, 0]])
          for k, z in enumerate(zs)]
    st = run(fr, tmp_path)
    ex = st.table("exit")
    assert ex[["step", "id"]].values.tolist() == [[2, 1]]
    assert ex.loc[0, "z"] == -0.0001 and ex.loc[0, "vz"] == -0.5


def test_clog_from_trajectory_and_sidecar(tmp_path):
    still = [[0.005, 0.005, 0.0006], [0.008, 0.005, 0.008]]
    fr = [frame(0, [1, 2], still, v=[[0, 0, -0.5], [0, 0, 0]]),  # flowing
          frame(1, [1, 2], still),  # Ek = 0 -> clog_start
          frame(2, [1, 2], still),
          frame(3, [1, 2], [[0.005, 0.005, -0.003], still[1]]),  # arch moved below: exit
          frame(4, [1, 2], [[0.005, 0.005, -0.004], still[1]], v=[[0, 0, -0.5], [0, 0, 0]])]
    side = {"dt": 1e-5, "geometry": {"base_z": 0.0}, "material": {"density": 2500.0},
            "clogs": [{"detected_step": 1, "removed_step": 3, "n_moved": 1,
                       "kinetic_energy": 0.0}]}
    st = run(fr, tmp_path, sidecar=side, geometry=None, material=None)
    fl = st.table("flow")
    assert fl[["step", "kind", "source"]].values.tolist() == [
        [1, "clog_start", "trajectory"], [1, "clog_start", "sidecar"],
        [3, "arch_removal", "trajectory"], [3, "clog_end", "trajectory"],
        [3, "arch_removal", "sidecar"], [3, "clog_end", "sidecar"]]
    ke = st.table("frames")["kinetic_energy"].values
    m = 2500.0 * 4 / 3 * np.pi * R**3
    assert ke[0] == pytest.approx(0.5 * m * 0.25, rel=1e-12) and ke[1] == 0.0


def _drifting_pair(n, digits):
    """A pair overlapping by 1e-8 m that drifts along x by 3.3e-8 m per frame.

    At full precision it is one contact open throughout (no collision); printed
    with ``digits`` significant digits its distance jumps by the 1e-7 m rounding.
    """
    fr = []
    for k in range(n):
        xi = 0.0203 + k * 3.3e-8
        xyz = np.array([[xi, 0.0005, 0.0203], [xi + 2 * R - 1e-8, 0.0005, 0.0203]])
        if digits is not None:
            xyz = np.array([[float(f"{c:.{digits}g}") for c in row] for row in xyz])
        fr.append(frame(k, [1, 2], xyz, precision=digits or 17,
                        box=np.array([[0, 0.05]] * 3)))
    return fr


def test_precision_hysteresis_removes_flips(tmp_path):
    full = run(_drifting_pair(60, None), tmp_path / "full")
    assert len(full.table("contact_begin")) == 0 and full.attrs["correction"] == "none"
    fr = _drifting_pair(60, 6)
    with pytest.warns(DataQualityWarning, match="precision"):
        extract(fr, tmp_path / "raw", dt=1e-5, geometry={}, material={}, correction="none")
    raw = len(EventStore.open(tmp_path / "raw").table("contact_begin"))
    assert raw == 10  # each %g rounding flip counts as a collision
    with pytest.warns(DataQualityWarning, match="hysteresis"):
        extract(fr, tmp_path / "hys", dt=1e-5, geometry={}, material={})
    st = EventStore.open(tmp_path / "hys")
    assert st.attrs["correction"] == "hysteresis" and st.attrs["precision"] == 6
    assert len(st.table("contact_begin")) == 0


def test_full_precision_has_no_correction(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        extract(pair_frames([0.0035, 0.0029]), tmp_path / "s", dt=1e-5, geometry={},
                material={})
    assert EventStore.open(tmp_path / "s").attrs["correction"] == "none"


def test_hertz_contact_time_paper_values():
    tc = hertz_contact_time(1e-3, 2500.0, 5e6, 0.45, speed=0.1)
    assert tc == pytest.approx(2.0e-4, rel=0.05)  # DOMAIN.md: about 2.0e-4 s = 20 dt
    assert missed_fraction(10 * tc, tc) == pytest.approx(0.9)
    assert missed_fraction(0.5 * tc, tc) == 0.0
    mat = {"diameter": 1e-3, "density": 2500.0, "youngs_modulus": 5e6, "poisson_ratio": 0.45}
    with pytest.warns(DataQualityWarning, match=r"about 90 % of collisions"):
        out = check_dump_interval(int(round(10 * tc / 1e-6)), 1e-6, mat)
    assert out["missed_fraction"] == pytest.approx(0.9, abs=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_dump_interval(1, 1e-5, mat)["missed_fraction"] == 0.0


def test_bad_input_errors(tmp_path):
    fr = pair_frames([0.0035, 0.0034])
    with pytest.raises(DumpFormatError, match="increasing step order"):
        extract([fr[1], fr[0]], tmp_path / "a", dt=1e-5, geometry={}, material={})
    with pytest.raises(ParameterError, match="time step is unknown"):
        extract(fr, tmp_path / "b", geometry={}, material={})
    nor = [Frame(step=0, box=BOX, periodic=(False,) * 3, ids=np.array([1]),
                 columns={"x": np.zeros(1), "y": np.zeros(1), "z": np.zeros(1)})]
    with pytest.raises(ParameterError, match="no radius"):
        extract(nor, tmp_path / "c", dt=1e-5, geometry={}, material={})
    with pytest.raises(ParameterError, match="correction"):
        extract(fr, tmp_path / "d", dt=1e-5, correction="magic")


def test_frame_errors_name_the_frame(tmp_path):
    big = [frame(0, [1, 2**31 + 5], [[0.002, 0.005, 0.005], [0.0029, 0.005, 0.005]])]
    with pytest.raises(DumpFormatError, match=r"hand: frame at step 0: particle ids must lie"):
        extract(big, tmp_path / "a", dt=1e-5, geometry={}, material={})
    f = frame(0, [1, 2], [[0.002, 0.005, 0.005], [0.0029, 0.005, 0.005]],
              periodic=(True, False, False))
    tilted = Frame(step=0, box=f.box, periodic=f.periodic, ids=f.ids, columns=f.columns,
                   tilt=np.array([0.001, 0.0, 0.0]), source="tri")
    with pytest.raises(DumpFormatError, match="triclinic box"):
        extract([tilted], tmp_path / "b", dt=1e-5, geometry={}, material={})
    thin = frame(0, [1, 2], [[0.002, 0.005, 0.005], [0.0029, 0.005, 0.005]],
                 periodic=(True, False, False), box=np.array([[0, 0.0015], [0, 0.01], [0, 0.01]]))
    with pytest.raises(DumpFormatError, match="step 0: periodic axis x"):
        extract([thin], tmp_path / "c", dt=1e-5, geometry={}, material={})


def test_prefetch_forwards_reader_errors_and_stops(tmp_path):
    import threading

    def frames():
        yield from pair_frames([0.0035, 0.0029, 0.0035])
        raise DumpFormatError("broken.dump", 7, "truncated frame")

    with pytest.raises(DumpFormatError, match="broken.dump:7: truncated frame"):
        extract(frames(), tmp_path / "a", dt=1e-5, geometry={}, material={}, prefetch=2)
    fr = pair_frames([0.0035, 0.0035, 0.0035])
    bad = [*fr, frame(1, [1, 2], [[0.002, 0.005, 0.005], [0.0035, 0.005, 0.005]])]
    with pytest.raises(DumpFormatError, match="increasing step order"):
        extract(iter(bad * 50), tmp_path / "b", dt=1e-5, geometry={}, material={},
                prefetch=2)
    assert not [t for t in threading.enumerate() if t.name == "collisio-prefetch"]
    # the same tables with and without read-ahead
    xs = [0.0035, 0.00295, 0.0029, 0.0031, 0.0035]
    a = run(pair_frames(xs), tmp_path / "c", prefetch=0).table("contact_end")
    b = run(pair_frames(xs), tmp_path / "d", prefetch=3).table("contact_end")
    assert a.equals(b) and len(a) == 1
