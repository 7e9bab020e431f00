"""The kinematic %g correction: kernel twins and exact counts on hand-built cases.

In the hand-built cases the particles move at constant velocity with zero force,
so that the velocity-Verlet step of the dumped velocities is the exact motion, and
the positions are printed with 6 significant digits near 0.02 m (1e-7 m rounding).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from collisio.events import DataQualityWarning
from collisio.events.kernels import pair_keys
from collisio.events.kernels.kinematic import (
    HI,
    LO,
    A,
    V,
    begin_backdate,
    kinematic_bounds,
    kinematic_tolerance,
)
from collisio.events.precision import coordinate_quantum
from collisio.readers.frame import Frame
from collisio.store import EventStore
from collisio.workflows.extraction import extract

from .precision_twins import backdate, bounds, quantum, tolerance

R = 0.0005
DT = 1e-5
BOX = np.array([[0.0, 0.05], [0.0, 0.05], [0.0, 0.05]])


def _g(a, digits):
    return np.array([float(f"{c:.{digits}g}") for c in np.ravel(a)]).reshape(np.shape(a))


def _frame(step, ids, xyz, v, digits):
    xyz = np.asarray(xyz, float)
    v = np.asarray(v, float)
    if digits is not None:
        xyz, v = _g(xyz, digits), _g(v, digits)
    cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "vx": v[:, 0], "vy": v[:, 1],
            "vz": v[:, 2], "fx": np.zeros(len(xyz)), "fy": np.zeros(len(xyz)),
            "fz": np.zeros(len(xyz)), "radius": np.full(len(xyz), R)}
    return Frame(step=step, box=BOX, periodic=(False, False, False),
                 ids=np.asarray(ids, np.int64), columns=cols, source="hand",
                 precision=digits or 17)


def _pair(n, x0, speed, digits, gap0=0.0):
    """Particle 2 moves along x at ``speed`` (m/s) towards particle 1, which rests.

    Its surface gap at step 0 is ``x0``, m (negative: overlap).
    """
    fr = []
    for k in range(n):
        xi = np.array([0.0203, 0.0005, 0.0203])
        xj = xi + [2 * R + x0 - speed * DT * k, 0.0, 0.0]
        fr.append(_frame(k, [1, 2], np.array([xi, xj]), [[0, 0, 0], [-speed, 0, 0]], digits))
    return fr


def _store(frames, path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        extract(frames, path, dt=DT, geometry={}, material={"density": 2500.0},
                sample_every=0, **kw)
    return EventStore.open(path)


def _begins(frames, path, **kw):
    return EventStore.open(_store(frames, path, **kw).path).table("contact_begin")


# ------------------------------------------------------------------ twins
@pytest.mark.parametrize("seed", range(6))
def test_bounds_equal_the_numpy_twin(seed):
    rng = np.random.default_rng(seed)
    n = 40
    prev_ids = np.sort(rng.choice(100, n, replace=False)).astype(np.int64)
    ids = np.sort(np.concatenate([rng.choice(prev_ids, n - 8, replace=False),
                                  rng.choice(np.arange(100, 120), 8, replace=False)]))
    true_prev = rng.uniform(-0.03, 0.04, (n, 3))
    pv = rng.normal(0, 0.3, (n, 3))
    pa = rng.normal(0, 50, (n, 3))
    pa[rng.random(n) < 0.3] = np.nan  # no forces: trapezoid rule
    q = quantum(true_prev, 6)
    plo = true_prev - rng.uniform(0, 0.5, (n, 3)) * q
    phi = true_prev + rng.uniform(0, 0.5, (n, 3)) * q
    loc = {int(p): k for k, p in enumerate(prev_ids)}
    true = np.empty((len(ids), 3))
    vel = rng.normal(0, 0.3, (len(ids), 3))
    for r, p in enumerate(ids):
        k = loc.get(int(p))
        if k is None:
            true[r] = rng.uniform(-0.03, 0.04, 3)
        else:
            a = np.nan_to_num(pa[k])
            true[r] = true_prev[k] + DT * pv[k] + 0.5 * DT * DT * a
            vel[r] = pv[k] + DT * a
            if rng.random() < 0.1:
                true[r, 0] += 1e-3  # moved by hand: restarts
    pos = _g(true, 6)
    force = rng.normal(0, 1e-4, (len(ids), 3))
    mass = rng.uniform(1e-6, 2e-6, len(ids))
    prev = np.hstack([plo, phi, pv, pa])
    for carry in (True, False):
        st, est, half, carried, hmax = kinematic_bounds(prev_ids, prev, ids, pos, tuple(vel.T),
                                                        tuple(force.T), mass, DT, carry, 6)
        assert hmax == half.max()
        lo, hi = st[:, LO:LO + 3], st[:, HI:HI + 3]
        tl, th, te, tw = bounds(prev_ids, plo, phi, pv, pa, ids, pos, vel, DT, carry, 6)
        for a, b in ((lo, tl), (hi, th), (est, te), (half, tw)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-18)
        assert (carried > 0) == carry
        np.testing.assert_array_equal(st[:, V:V + 3], vel)
        np.testing.assert_allclose(st[:, A:A + 3], force / mass[:, None], rtol=1e-15)
        st, *_ = kinematic_bounds(prev_ids, prev, ids, pos, tuple(vel.T), None, None, DT, carry,
                                  6)
        assert np.isnan(st[:, A:A + 3]).all()
        inside = (true >= lo - 1e-15) & (true <= hi + 1e-15)
        assert inside.all()  # the true coordinate is always kept


def test_tolerance_and_backdate_equal_the_numpy_twins():
    rng = np.random.default_rng(7)
    n = 30
    half = rng.uniform(0, 5e-8, (n, 3))
    i, j = np.triu_indices(n, 1)
    ov = rng.normal(0, 1e-7, i.shape[0])
    ids = np.arange(1, n + 1, dtype=np.int64)
    keys = pair_keys(ids[i], ids[j])
    est = rng.uniform(0.01, 0.012, (n, 3))
    est[:, 1] = 0.0005
    vel = rng.normal(0, 0.5, (n, 3))
    vel[:3] = 0.0  # pairs at rest keep their state
    state = np.hstack([np.zeros((n, 6)), vel, np.zeros((n, 3))])
    open_keys = np.sort(rng.choice(keys, 150, replace=False))
    box = np.array([[0.0, 0.013], [0.0, 0.001], [0.0, 0.013]])
    for per in ((False, False, False), (True, False, True)):
        args = (i, j, keys, ov, open_keys, 1.5e-7, 1.0)
        got = kinematic_tolerance(half, est, state, box, per, *args)
        np.testing.assert_allclose(got, tolerance(half, est, vel, box, per, *args), rtol=1e-14,
                                   atol=0)
        assert (got == 0).any() and (got > 0).any()

    rad = np.full(n, R)
    prev_ids = ids[rng.random(n) < 0.9]
    pv = rng.normal(0, 0.5, (prev_ids.shape[0], 3))
    pa = rng.normal(0, 100, (prev_ids.shape[0], 3))
    pa[::4] = np.nan
    ended = np.sort(rng.choice(keys, 20, replace=False))
    for per in ((False, False, False), (True, False, True)):
        prev = np.hstack([np.zeros((prev_ids.shape[0], 6)), pv, pa])
        got = begin_backdate(est, rad, ids, i, j, keys, prev_ids, prev, state, box, per, DT,
                             ended)
        want = backdate(est, rad, ids, i, j, keys, prev_ids, pv, pa, vel, box, per, DT, ended)
        np.testing.assert_array_equal(got, want)
        assert 0 < got.sum() < got.shape[0]


def test_backdate_exact_cases():
    ids = np.array([1, 2], dtype=np.int64)
    est = np.array([[0.01, 0.0005, 0.01], [0.01 + 2 * R - 3e-8, 0.0005, 0.01]])  # 3e-8 overlap
    rad = np.full(2, R)
    key = pair_keys(ids[:1], ids[1:])
    box = np.array([[0, 0.05]] * 3, float)
    per = (False, False, False)
    v = np.array([[0.0, 0, 0], [-2e-3, 0, 0]])  # 2e-8 m per step towards 1
    acc = np.zeros((2, 3))

    def back(vv, ended=(), prev=ids):
        st = np.hstack([np.zeros((2, 6)), vv, acc])
        return int(begin_backdate(est, rad, ids, [0], [1], key, prev, st[prev - 1], st, box,
                                  per, DT, np.array(ended, np.int64))[0])

    assert back(v) == 1  # one step back the overlap was 1e-8 > 0
    assert back(v * 2) == 0  # 4e-8 per step: apart one step back
    assert back(-v) == 1  # separating: it overlapped more one step back
    assert back(v, ended=key) == 0  # the previous contact ended there
    assert back(v, prev=ids[:1]) == 0  # particle 2 was not dumped


# ------------------------------------------------------------------ exact counts
def test_slow_approach_begins_on_the_right_step(tmp_path):
    """2.137e-8 m per step, a fifth of the rounding, towards a grain at rest.

    The hysteresis begins late; the kinematic correction begins on the step.
    """
    fr15 = _pair(40, 3.3e-7, 2.137e-3, None)
    full = _begins(fr15, tmp_path / "full")
    assert full["step"].tolist() == [16]  # gap 3.3e-7 - k * 2.137e-8: -1.2e-8 at k = 16
    frg = _pair(40, 3.3e-7, 2.137e-3, 6)
    hyst = _begins(frg, tmp_path / "hyst", correction="hysteresis")
    kin = _begins(frg, tmp_path / "kin")  # auto: kinematic
    assert EventStore.open(tmp_path / "kin").attrs["correction"] == "kinematic"
    assert len(hyst) == 1 and hyst["step"][0] >= 16 + 5  # about tol / 2e-8 = 8 steps late
    assert kin["step"].tolist() == [16]


def test_resting_overlap_that_rounding_flips_is_one_contact(tmp_path):
    """Two grains overlapping by 1e-8 m drift together at 3.3e-3 m/s (3.3e-8 m a step).

    Full precision: one contact open throughout, no collision.  Printed at %g
    without correction the rounding flips it 10 times; both corrections count 0
    (the pair does not move relative to itself, so no threshold 0 applies to it).
    """
    fr = []
    for k in range(60):
        xi = np.array([0.0203 + k * 3.3e-8, 0.0005, 0.0203])
        xyz = np.array([xi, xi + [2 * R - 1e-8, 0, 0]])
        fr.append(_frame(k, [1, 2], xyz, [[3.3e-3, 0, 0]] * 2, 6))
    assert len(_begins(fr, tmp_path / "raw", correction="none")) == 10
    assert len(_begins(fr, tmp_path / "hyst", correction="hysteresis")) == 0
    st = _store(fr, tmp_path / "kin", correction="kinematic")
    assert len(st.table("contact_begin")) == 0 and len(st.table("contact_end")) == 0


def test_grazing_collision_below_the_rounding_is_counted(tmp_path):
    """A collision whose peak overlap, 6.1e-8 m, is below the %g bound (1.7e-7 m).

    The hysteresis cannot see it; the narrowed positions can, on the right steps.
    """
    def frames(digits):
        fr = []
        for k in range(60):  # approach for 30 steps at 2.137e-8 m a step, then recede
            s = k if k <= 30 else 60 - k
            xi = np.array([0.0203, 0.0005, 0.0203])
            xj = xi + [2 * R + 5.8e-7 - 2.137e-8 * s, 0, 0]  # peak overlap 6.1e-8 at 30
            v = -2.137e-3 if k < 30 else 2.137e-3
            fr.append(_frame(k, [1, 2], np.array([xi, xj]), [[0, 0, 0], [v, 0, 0]], digits))
        return fr
    full = _store(frames(None), tmp_path / "full")
    fb, fe = full.table("contact_begin"), full.table("contact_end")
    assert fb["step"].tolist() == [28] and fe["step"].tolist() == [33]
    assert len(_begins(frames(6), tmp_path / "hyst", correction="hysteresis")) == 0
    kin = _store(frames(6), tmp_path / "kin")
    assert kin.table("contact_begin")["step"].tolist() == [28]
    assert abs(int(kin.table("contact_end")["step"][0]) - 33) <= 1


def test_kinematic_resume_equals_one_pass(tmp_path):
    frg = _pair(40, 3.3e-7, 2.137e-3, 6)
    one = _store(frg, tmp_path / "one", segment_frames=5)
    _store(frg[:13], tmp_path / "two", segment_frames=5)
    two = _store(frg, tmp_path / "two", segment_frames=5)
    for t in ("contact_begin", "contact_end", "frames"):
        a, b = one.table(t), two.table(t)
        assert a.equals(b), t


def test_full_precision_path_ignores_the_correction(tmp_path):
    """At full precision 'auto' is 'none': same events as before the correction existed."""
    fr = _pair(40, 3.3e-7, 2.137e-3, None)
    st = _store(fr, tmp_path / "s")
    assert st.attrs["correction"] == "none"
    assert coordinate_quantum(np.array([0.0203]), 6)[0] == pytest.approx(1e-7)


def test_interval_half_width_is_half_the_printed_quantum_at_every_decade():
    """The exponent-bit quantum of the bounds kernel against decimal formatting."""
    rng = np.random.default_rng(3)
    p10 = 10.0 ** np.arange(-12, 6)
    vals = np.concatenate([p10, np.nextafter(p10, 0), np.nextafter(p10, 1),
                           rng.uniform(-1, 1, 3000) * 10.0 ** rng.integers(-12, 6, 3000)])
    pos = np.resize(vals, (vals.size // 3, 3))
    n = pos.shape[0]
    zero = (np.zeros(n),) * 3
    for digits in (6, 8):
        _, est, half, _, _ = kinematic_bounds(np.empty(0, np.int64), np.empty((0, 12)),
                                           np.arange(n), pos, zero, None, None, DT, False,
                                           digits)
        # (hi - lo) / 2 of x +- h loses ulp(x) / h, up to 2e-8 relative; a wrong decade is 10x
        np.testing.assert_allclose(half, 0.5 * quantum(pos, digits), rtol=1e-6)
        np.testing.assert_allclose(est, pos, rtol=1e-15)
