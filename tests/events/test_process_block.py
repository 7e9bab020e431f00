"""``EventExtractor.process_block`` against ``process`` frame by frame, bit for bit.

Every table (columns, dtypes, row order, bytes), the state afterwards, the
counters, the errors and the warnings of ``process_block`` must be those of
``for f in block.frames(): ex.process(f)``, on the real fixtures (clogs and a
sidecar, flow, LAMMPS dumps) and on hand-built frames with known events.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from collisio.errors import CollisioError
from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.readers import open_dump
from collisio.readers.block import FrameBlock
from collisio.readers.frame import Frame
from collisio.sidecar import load_sidecar

ROOT = Path(__file__).resolve().parents[2] / "fixtures"
D3 = ROOT / "silo_D3_clog"
D6 = ROOT / "silo_D6_flow"
LAMMPS = ROOT / "lammps_features"


# ------------------------------------------------------------------ helpers
def sidecar_config(folder: Path, **kw) -> ExtractorConfig:
    """The extraction workflow's configuration of a fixture run (correction none)."""
    sc = load_sidecar(folder / "run.json")
    geo, mat = sc.get("geometry") or {}, sc.get("material") or {}
    opts = dict(dt=float(sc["dt"]), dump_interval=int(sc["dumps"]["trajectory"]["interval"]),
                base_z=geo.get("base_z"), radius=float(mat["diameter"]) / 2,
                density=mat.get("density"), n_particles=sc.get("n_particles"),
                sidecar_clogs=list(sc.get("clogs") or []),
                outlet_center_x=geo.get("outlet_center_x"),
                outlet_width=geo.get("outlet_width"), sample_every=100)
    opts.update(kw)
    return ExtractorConfig(**opts)


_FRAMES: dict[Path, list[Frame]] = {}


def read(path: Path) -> list[Frame]:
    """The frames of a dump (cached), without ``ITEM: TIME`` (a block holds none)."""
    if path not in _FRAMES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _FRAMES[path] = [dataclasses.replace(f, time=None)
                             for f in open_dump(path).iter_frames()]
    return _FRAMES[path]


def split(n: int, how: str, seed: int = 0) -> list[tuple[int, int]]:
    """Frame ranges of blocks: one frame each, random sizes, or all in one."""
    if how == "one":
        return [(k, k + 1) for k in range(n)]
    if how == "all":
        return [(0, n)]
    rng = np.random.default_rng(seed)
    cuts, k = [], 0
    while k < n:
        m = int(rng.integers(1, 40)) if rng.random() < 0.8 else int(rng.integers(40, 400))
        cuts.append((k, min(n, k + m)))
        k += m
    return cuts


def per_frame(config, frames, state=None):
    """``process`` over the frames: the extractor and its flushed tables."""
    ex = EventExtractor(config) if state is None else EventExtractor.from_state(config, state)
    for f in FrameBlock.from_frames(frames).frames():
        ex.process(f)
    return ex


def by_block(config, frames, how, state=None, seed=0):
    """``process_block`` over blocks of the frames (``split(how)``)."""
    ex = EventExtractor(config) if state is None else EventExtractor.from_state(config, state)
    for a, b in split(len(frames), how, seed):
        ex.process_block(FrameBlock.from_frames(frames[a:b]))
    return ex


def assert_same_tables(ta: dict, tb: dict) -> None:
    """Every table, column, dtype and byte equal."""
    assert list(ta) == list(tb)
    for t in ta:
        assert list(ta[t]) == list(tb[t]), t
        for c in ta[t]:
            x, y = ta[t][c], tb[t][c]
            assert x.dtype == y.dtype, (t, c, x.dtype, y.dtype)
            assert x.shape == y.shape, (t, c, x.shape, y.shape)
            assert x.tobytes() == y.tobytes(), (t, c)


def assert_same_state(a: EventExtractor, b: EventExtractor) -> None:
    """The checkpoints and counters equal (arrays by dtype and bytes)."""
    sa, sb = a.state(), b.state()
    assert list(sa) == list(sb)
    for k in sa:
        x, y = np.asarray(sa[k]), np.asarray(sb[k])
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k
    assert (a.n_frames, a.last_step, a.buffered_frames, a.buffered_bytes) == (
        b.n_frames, b.last_step, b.buffered_frames, b.buffered_bytes)


def assert_same(a: EventExtractor, b: EventExtractor) -> dict:
    """Same state and counters, then the same flushed tables (returned)."""
    assert_same_state(a, b)
    ta, tb = a.flush(), b.flush()
    assert_same_tables(ta, tb)
    return ta


def rows(tables: dict, name: str) -> int:
    return len(tables[name]["step"])


def test_the_comparison_sees_one_changed_bit():
    frames = read(D6 / "traj.dump.gz")[:200]
    cfg = sidecar_config(D6)
    ta = per_frame(cfg, frames).flush()
    tb = by_block(cfg, frames, "all").flush()
    assert_same_tables(ta, tb)
    assert rows(ta, "contact_begin") > 0
    tb["contact_begin"]["vn"][0] = np.nextafter(tb["contact_begin"]["vn"][0], np.inf)
    with pytest.raises(AssertionError):
        assert_same_tables(ta, tb)
    tb = by_block(cfg, frames, "all").flush()
    tb["frames"]["kinetic_energy"] = tb["frames"]["kinetic_energy"].astype(np.float32)
    with pytest.raises(AssertionError):
        assert_same_tables(ta, tb)


# ------------------------------------------------------------ the fixtures
@pytest.mark.parametrize("how", ["one", "random", "all"])
def test_clog_fixture_with_sidecar(how):
    frames = read(D3 / "traj.dump.gz")
    cfg = sidecar_config(D3, sample_every=37)
    a, b = per_frame(cfg, frames), by_block(cfg, frames, how)
    t = assert_same(a, b)
    # the run clogs: trajectory clogs, their removal and the sidecar's rows, exits, begins
    assert set(t["flow"]["source"].tolist()) == {0, 1}
    assert rows(t, "exit") > 0 and rows(t, "contact_begin") > 100
    assert rows(t, "frames") == len(frames)


@pytest.mark.parametrize("how", ["one", "random", "all"])
def test_flow_fixture(how):
    frames = read(D6 / "traj.dump.gz")
    cfg = sidecar_config(D6)
    t = assert_same(per_frame(cfg, frames), by_block(cfg, frames, how, seed=3))
    assert rows(t, "exit") > 0 and rows(t, "samples") > 0


def test_flow_fixture_same_as_the_readers_own_frames():
    """The reader's frames (their own arrays, not views of a block) give the same tables."""
    frames = read(D6 / "traj.dump.gz")
    cfg = sidecar_config(D6)
    a = EventExtractor(cfg)
    for f in frames:
        a.process(f)
    assert_same(a, by_block(cfg, frames, "random", seed=5))


@pytest.mark.parametrize("folder", [D3, D6])
@pytest.mark.parametrize("how", ["one", "random", "all"])
def test_from_a_checkpoint_mid_run(folder, how):
    frames = read(folder / "traj.dump.gz")
    cfg = sidecar_config(folder, sample_every=11)
    half = len(frames) // 2 + 3
    state = per_frame(cfg, frames[:half]).state()
    a = per_frame(cfg, frames[half:], state)
    b = by_block(cfg, frames[half:], how, state, seed=7)
    assert_same(a, b)


def test_a_checkpoint_taken_by_blocks_continues_per_frame():
    frames = read(D3 / "traj.dump.gz")
    cfg = sidecar_config(D3)
    a = per_frame(cfg, frames)
    b = by_block(cfg, frames[:4000], "random", seed=2)
    c = EventExtractor.from_state(cfg, b.state())
    for f in frames[4000:]:
        c.process(f)
    ta = a.flush()
    tb, tc = b.flush(), c.flush()
    for t in ta:
        for col in ta[t]:
            joined = np.concatenate([tb[t][col], tc[t][col]])
            assert joined.dtype == ta[t][col].dtype and joined.tobytes() == ta[t][col].tobytes()
    sa, sc = a.state(), c.state()
    for k in sa:
        assert np.asarray(sa[k]).tobytes() == np.asarray(sc[k]).tobytes(), k


LAMMPS_DUMPS = ["element.dump", "logsteps.dump", "one_frame.dump", "real.dump", "scaled.dump",
                "si_units_time.dump", "unwrapped.dump"]


@pytest.mark.parametrize("name", LAMMPS_DUMPS)
@pytest.mark.parametrize("how", ["one", "random", "all"])
def test_lammps_fixtures(name, how):
    frames = read(LAMMPS / name)
    steps = [f.step for f in frames]
    interval = max(1, min(np.diff(steps), default=1))
    box = np.asarray(frames[0].box)
    cfg = ExtractorConfig(dt=1e-5, dump_interval=int(interval), sample_every=3,
                          radius=float((box[:, 1] - box[:, 0]).min()) / 10, density=2500.0,
                          base_z=float(np.median(frames[0].columns["z"])))
    t = assert_same(per_frame(cfg, frames), by_block(cfg, frames, how, seed=11))
    assert rows(t, "frames") == len(frames)


# ------------------------------------------------------- hand-built frames
def frame(step, ids, x, y=None, z=None, *, r=0.5, v=None, box=((-10, 10),) * 3,
          periodic=(False, False, False), radius_column=True, source="hand.dump"):
    ids = np.asarray(ids, dtype=np.int64)
    n = ids.shape[0]
    cols = {"x": np.asarray(x, float),
            "y": np.zeros(n) if y is None else np.asarray(y, float),
            "z": np.zeros(n) if z is None else np.asarray(z, float)}
    if radius_column:
        cols["radius"] = np.full(n, float(r))
    if v is not None:
        v = np.asarray(v, float).reshape(n, 3)
        cols |= {"vx": v[:, 0].copy(), "vy": v[:, 1].copy(), "vz": v[:, 2].copy()}
    return Frame(step=int(step), box=np.asarray(box, float), periodic=tuple(periodic),
                 ids=ids, columns=cols, source=source)


def both(cfg, frames, how="all", state=None):
    a = per_frame(cfg, frames, state)
    b = by_block(cfg, frames, how, state)
    return assert_same(a, b)


HOWS = ["one", "random", "all"]


@pytest.mark.parametrize("how", HOWS)
def test_two_grains_approach_touch_and_separate(how):
    # centres 0 and d: contact while d < 1 (radii 0.5)
    ds = [1.5, 1.2, 0.99, 0.95, 0.97, 1.01, 1.3, 0.9, 1.1]
    v = [[1.0, 0, 0], [-1.0, 0, 0]]
    frames = [frame(10 * k, [1, 2], [0.0, d], v=v) for k, d in enumerate(ds)]
    cfg = ExtractorConfig(dt=1e-3, dump_interval=10, sample_every=2, density=1.0)
    t = both(cfg, frames, how)
    assert t["contact_begin"]["step"].tolist() == [20, 70]
    assert t["contact_end"]["step"].tolist() == [50, 80]
    assert t["contact_end"]["begin_step"].tolist() == [20, 70]
    np.testing.assert_allclose(t["contact_end"]["duration"], [0.03, 0.01])
    np.testing.assert_allclose(t["contact_end"]["peak_overlap"], [0.05, 0.1])
    assert t["contact_begin"]["vn"].tolist() == [2.0, 2.0]
    assert t["contact_begin"]["flags"].tolist() == [0, 0]
    assert t["frames"]["ncontacts"].tolist() == [0, 0, 1, 1, 1, 0, 0, 1, 0]


@pytest.mark.parametrize("how", HOWS)
def test_open_at_start_gap_and_membership(how):
    fr = [
        frame(0, [1, 2], [0.0, 0.9]),                  # open at the first frame
        frame(1, [1, 2], [0.0, 0.95]),
        frame(2, [1, 2], [0.0, 1.2]),                  # ends: begin -1, flag 4
        frame(5, [1, 2], [0.0, 0.9]),                  # gap: begins with flag 1
        frame(6, [1, 2, 3], [0.0, 0.9, 1.8]),          # 3 enters touching 2: flag 2
        frame(7, [1, 3], [0.0, 1.8]),                  # 2 leaves: both contacts end, flag 2
        frame(8, [1, 3, 4], [0.0, 1.8, 2.7]),
        frame(20, [3, 4], [1.8, 3.0]),                 # gap, 1 leaves, 3-4 ends
        frame(21, [], []),                             # nobody
        frame(22, [3, 4], [1.8, 2.7]),                 # 3-4 again, both entered: flag 2
    ]
    cfg = ExtractorConfig(dt=0.5, dump_interval=1, sample_every=0)
    t = both(cfg, fr, how)
    cb, ce = t["contact_begin"], t["contact_end"]
    assert list(zip(cb["step"].tolist(), cb["i"].tolist(), cb["j"].tolist(),
                    cb["flags"].tolist(), strict=True)) == [
        (5, 1, 2, 1), (6, 2, 3, 2), (8, 3, 4, 2), (22, 3, 4, 2)]
    assert list(zip(ce["step"].tolist(), ce["i"].tolist(), ce["j"].tolist(),
                    ce["begin_step"].tolist(), ce["flags"].tolist(), strict=True)) == [
        (2, 1, 2, -1, 4), (7, 1, 2, 5, 2), (7, 2, 3, 6, 2), (20, 3, 4, 8, 1)]
    assert np.isnan(ce["duration"][0]) and ce["duration"][1:].tolist() == [1.0, 0.5, 6.0]
    assert t["frames"]["gap"].tolist() == [0, 0, 0, 1, 0, 0, 0, 1, 0, 0]
    assert t["frames"]["natoms"].tolist() == [2, 2, 2, 2, 3, 2, 3, 2, 0, 2]
    assert np.isnan(t["frames"]["kinetic_energy"]).all()  # no density, no velocities


@pytest.mark.parametrize("how", HOWS)
def test_periodic_wrap(how):
    box = ((0.0, 10.0), (-5, 5), (-5, 5))
    xs = [(0.2, 9.5), (0.1, 9.6), (9.9, 0.4), (1.0, 9.0), (0.05, 9.9)]
    fr = [frame(k, [1, 2], list(x), box=box, periodic=(True, False, False))
          for k, x in enumerate(xs)]
    cfg = ExtractorConfig(dt=1.0, dump_interval=1, sample_every=1)
    t = both(cfg, fr, how)
    # touching through the boundary at frames 0-2 (open at start), apart at 3, again at 4
    assert t["contact_begin"]["step"].tolist() == [4]
    assert t["contact_end"]["step"].tolist() == [3]
    assert t["contact_end"]["flags"].tolist() == [4]
    cx = t["contact_begin"]["cx"][0]
    assert 0.0 <= cx < 10.0 and min(cx, 10 - cx) < 0.1


@pytest.mark.parametrize("how", HOWS)
def test_exits_and_radius_from_the_config(how):
    # grain 2 crosses z = 0 at step 2 (from z = 0 exactly: at the plane is above it); grain 3
    # is below the base already; grain 4 enters below
    z = [[1.0, 0.5, -1.0], [1.0, 0.0, -1.2], [0.9, -0.2, -1.4], [0.9, -0.6, -1.6]]
    fr = [frame(k, [1, 2, 3], [0.0, 3.0, 6.0], z=z[k], v=np.arange(9.0) * (k + 1),
                radius_column=False) for k in range(4)]
    fr.append(frame(4, [1, 2, 3, 4], [0.0, 3.0, 6.0, 9.0], z=[1.0, -0.7, -1.7, -3.0],
                    v=np.ones(12), radius_column=False))
    cfg = ExtractorConfig(dt=1e-4, dump_interval=1, base_z=0.0, radius=0.5, density=10.0,
                          sample_every=2)
    t = both(cfg, fr, how)
    assert t["exit"]["step"].tolist() == [2] and t["exit"]["id"].tolist() == [2]
    assert t["exit"]["vz"].tolist() == [15.0]
    assert t["samples"]["radius"].tolist() == [0.5] * 10  # frames 0, 2, 4


@pytest.mark.parametrize("how", HOWS)
def test_clogs_removals_and_the_sidecar_rows(how):
    box = ((0.0, 10.0), (-5, 5), (-5, 5))
    still, moving = np.zeros(9), np.ones(9)
    xs = [[9.9, 3.0, 5.0], [0.1, 3.0, 5.25], [0.1, 3.0, 5.5], [0.1, 6.5, 5.5], [0.1, 6.5, 5.5],
          [0.1, 6.5, 5.5], [0.1, 6.5, 5.5]]
    vs = [still, still, still, still, still, moving, still]
    # 10: clog; 11: a wrap (no jump) and a drift of 0.25 (< d = 0.4); 12: the same drift
    # (0.5 since 10: a jump only against the wrong frame); 13: a jump (removal); 14: not
    # armed; 15: flow; 16: clog; 17: grain 3, over the outlet, gone (removal); 18: flow
    per = (True, False, False)
    fr = [frame(10 + k, [1, 2, 3], x, r=0.2, v=v, box=box, periodic=per)
          for k, (x, v) in enumerate(zip(xs, vs, strict=True))]
    fr += [frame(17, [1, 2], [0.1, 6.5], r=0.2, v=still[:6], box=box, periodic=per),
           frame(18, [1, 2], [0.1, 6.5], r=0.2, v=moving[:6], box=box, periodic=per)]
    clogs = [{"detected_step": 5, "removed_step": 9}, {"detected_step": 12, "removed_step": 17},
             {"detected_step": 18}]
    cfg = ExtractorConfig(dt=0.1, dump_interval=1, base_z=-4.0, density=1.0,
                          outlet_center_x=5.0, outlet_width=1.2, sidecar_clogs=clogs,
                          sample_every=3)
    t = both(cfg, fr, how)
    fl = t["flow"]
    got = list(zip(fl["step"].tolist(), fl["kind"].tolist(), fl["source"].tolist(),
                   strict=True))
    start, end, removal = 0, 1, 2
    traj, side = 0, 1
    assert got == [(10, start, traj), (12, start, side), (13, removal, traj), (13, end, traj),
                   (16, start, traj), (17, removal, traj), (17, end, traj), (17, removal, side),
                   (17, end, side), (18, start, side)]


def test_the_mass_column_and_no_velocities():
    frames = read(LAMMPS / "real.dump")
    cfg = ExtractorConfig(dt=1e-15, dump_interval=5, radius=1e-10, sample_every=1)
    t = both(cfg, frames)
    assert np.isfinite(t["frames"]["kinetic_energy"]).all()
    frames = read(LAMMPS / "element.dump")
    t = both(ExtractorConfig(dt=1.0, dump_interval=100, density=3.0), frames)
    assert np.isnan(t["frames"]["kinetic_energy"]).all()
    assert np.isnan(t["samples"]["vx"]).all()


# ------------------------------------------------------------------ errors
def outcome(fn):
    """The error (type, message) of ``fn()``, or None."""
    try:
        fn()
    except (CollisioError, ValueError, IndexError) as exc:
        return type(exc), str(exc)
    return None


def errors_agree(cfg, good, bad_blocks, expect):
    """Blocks that raise: the same error, then the same state and tables as per frame."""
    a, b = EventExtractor(cfg), EventExtractor(cfg)
    for f in good:
        a.process(f)
    b.process_block(FrameBlock.from_frames(good))
    for blk in bad_blocks:
        block = FrameBlock.from_frames(blk)
        ea = outcome(lambda blk=block: [a.process(f) for f in blk.frames()])
        eb = outcome(lambda blk=block: b.process_block(blk))
        assert ea == eb
        assert ea is not None and expect in ea[1]
        assert_same_state(a, b)
    assert_same(a, b)


def test_steps_not_increasing_within_and_across_blocks():
    good = [frame(k, [1, 2], [0.0, 0.9 + 0.05 * k]) for k in range(4)]
    cfg = ExtractorConfig(dt=1.0, dump_interval=1)
    within = [frame(4, [1, 2], [0.0, 0.8]), frame(5, [1, 2], [0.0, 2.0]),
              frame(5, [1, 2], [0.0, 0.8]), frame(6, [1, 2], [0.0, 0.8])]
    across = [frame(2, [1, 2], [0.0, 0.8])]
    errors_agree(cfg, good, [within, across], "increasing step order")


def test_ids_not_increasing():
    good = [frame(k, [1, 2, 3], [0.0, 0.9, 5.0]) for k in range(3)]
    bad = [frame(3, [1, 2, 3], [0.0, 1.2, 5.0]), frame(4, [1, 3, 2], [0.0, 0.9, 5.0])]
    errors_agree(ExtractorConfig(dt=1.0, dump_interval=1), good, [bad],
                 "ids are not strictly increasing")


@pytest.mark.parametrize("what", ["nan", "radius", "periodic", "id"])
def test_bad_values_raise_the_per_frame_error(what):
    good = [frame(k, [1, 2], [0.0, 0.9]) for k in range(3)]
    bad = frame(3, [1, 2], [0.0, 0.8])
    if what == "nan":
        bad.columns["x"][1] = np.nan
        expect = "NaN"
    elif what == "radius":
        bad.columns["radius"][0] = -1.0
        expect = "radius must be >= 0"
    elif what == "periodic":
        good = [frame(k, [1, 2], [0.0, 0.9], box=((0, 2.5), (-5, 5), (-5, 5)),
                      periodic=(True, False, False)) for k in range(3)]
        bad = frame(3, [1, 2], [0.0, 0.9], r=0.7, box=((0, 2.5), (-5, 5), (-5, 5)),
                    periodic=(True, False, False))
        expect = "less than twice the contact cut-off"
    else:
        bad = frame(3, [1, 2**31], [0.0, 0.9])
        expect = "particle ids must lie in"
    after = [frame(4, [1, 2], [0.0, 0.8], box=bad.box, periodic=bad.periodic)]
    errors_agree(ExtractorConfig(dt=1.0, dump_interval=1), good, [[bad] + after], expect)


@pytest.mark.parametrize("missing", ["radius", "z"])
def test_no_radius_or_no_positions_raise_as_per_frame(missing):
    fr = [frame(k, [1, 2], [0.0, 0.9], radius_column=False) for k in range(2)]
    cfg = ExtractorConfig(dt=1.0, dump_interval=1, radius=None if missing == "radius" else 0.5)
    if missing == "z":
        fr = [dataclasses.replace(f, columns={c: v for c, v in f.columns.items() if c != "z"})
              for f in fr]
    a, b = EventExtractor(cfg), EventExtractor(cfg)
    block = FrameBlock.from_frames(fr)
    ea = outcome(lambda: [a.process(f) for f in block.frames()])
    eb = outcome(lambda: b.process_block(block))
    assert ea == eb and ea is not None and missing in ea[1]
    assert_same(a, b)


# -------------------------------------------------------------- hysteresis
@pytest.fixture(scope="module")
def d3_at_g(tmp_path_factory) -> list[Frame]:
    """The D = 3 d run re-printed at ``%g`` (6 digits, as LIGGGHTS prints by default)."""
    from collisio.readers import write_dump

    path = tmp_path_factory.mktemp("g") / "traj_g.dump"
    write_dump(path, read(D3 / "traj.dump.gz"), "%g")
    return read(path)


@pytest.mark.parametrize("how", HOWS)
def test_hysteresis_on_g_printed_frames(d3_at_g, how):
    frames = d3_at_g
    assert frames[0].precision == 6
    cfg = sidecar_config(D3, correction="hysteresis", precision=6, sample_every=50)
    none = per_frame(sidecar_config(D3, precision=6, sample_every=50), frames).flush()
    t = assert_same(per_frame(cfg, frames), by_block(cfg, frames, how, seed=4))
    # the hysteresis merges the begins the rounding splits: fewer than without it
    assert 0 < rows(t, "contact_begin") < rows(none, "contact_begin")


@pytest.mark.parametrize("how", ["random", "all"])
def test_hysteresis_from_a_checkpoint_and_wider(d3_at_g, how):
    frames = d3_at_g
    cfg = sidecar_config(D3, correction="hysteresis", precision=6, width=2.5, sample_every=9)
    state = per_frame(cfg, frames[:3000]).state()
    assert_same(per_frame(cfg, frames[3000:], state),
                by_block(cfg, frames[3000:], how, state, seed=8))


def test_hysteresis_margins_are_the_per_frame_ones(d3_at_g):
    from collisio.events.precision import max_quantum

    box = ((-1.0, 1.0), (-1, 1), (-1, 1))
    hand = [frame(0, [1, 2], [0.0, 0.5], box=box), frame(1, [1, 2], [-30.0, 0.5], box=box),
            frame(2, [], [], box=box), frame(3, [1, 2], [0.0, 7e5], box=box),
            frame(4, [1, 2], [np.nan, 0.5], box=box), frame(5, [1, 2], [-0.0, 0.0], box=box)]
    for frames in (d3_at_g[::7], hand):
        cfg = sidecar_config(D3, correction="hysteresis", precision=6, width=1.7)
        block = FrameBlock.from_frames(frames)
        pos = np.column_stack([block.columns[c] for c in "xyz"])
        margins, special = EventExtractor(cfg)._block_margins(block, pos)
        want = np.array([1.7 * 2.0 * max_quantum(f.positions, f.box, 6) for f in frames])
        # a NaN extent sets numpy's invalid flag: that frame takes the per-frame path
        nan = np.array([np.isnan(f.positions).any() for f in frames])
        assert (special == nan).all()
        assert margins[~nan].tobytes() == want[~nan].tobytes()


@pytest.mark.parametrize(("value", "expect"), [(np.nan, "NaN or inf"),
                                               (np.inf, "margin must be finite")])
def test_hysteresis_errors_as_per_frame(value, expect):
    good = [frame(k, [1, 2], [0.0, 0.9]) for k in range(3)]
    bad = frame(3, [1, 2], [0.0, 0.8])
    bad.columns["x"][1] = value  # inf: an infinite margin, refused before the positions
    cfg = ExtractorConfig(dt=1.0, dump_interval=1, correction="hysteresis", precision=6)
    errors_agree(cfg, good, [[bad, frame(4, [1, 2], [0.0, 0.8])]], expect)


# -------------------------------------------------- the other corrections
@pytest.mark.parametrize("correction", ["hysteresis", "kinematic"])
def test_other_corrections_and_their_warning(correction):
    frames = read(D6 / "traj.dump.gz")[:300]
    # precision above the printed one: the precision warning, once, on both paths
    cfg = sidecar_config(D6, correction=correction, precision=17)
    out = []
    for run in (per_frame, lambda c, f: by_block(c, f, "random", seed=1)):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            ex = run(cfg, frames)
        out.append((ex, [(x.category, str(x.message)) for x in w]))
    assert out[0][1] == out[1][1] and len(out[0][1]) == 1
    assert_same(out[0][0], out[1][0])


@pytest.mark.parametrize("how", HOWS)
def test_overflowing_speeds_warn_as_per_frame(how):
    """The squared speeds overflow at frames 1 and 3: a warning per component, both paths."""
    fr = [frame(k, [1, 2], [0.0, 3.0], v=np.full(6, 1e200 if k % 2 else 1.0))
          for k in range(5)]
    cfg = ExtractorConfig(dt=1.0, dump_interval=1, density=1.0, radius=0.5)
    out = []
    for run in (per_frame, lambda c, f: by_block(c, f, how)):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            ex = run(cfg, fr)
        out.append((ex, [(x.category, str(x.message)) for x in w]))
    assert out[0][1] == out[1][1]
    assert [c for c, _ in out[0][1]] == [RuntimeWarning] * 6  # vx, vy, vz; two frames
    t = assert_same(out[0][0], out[1][0])
    assert np.isinf(t["frames"]["kinetic_energy"][[1, 3]]).all()


def test_tilted_blocks_go_frame_by_frame():
    """A block of triclinic frames (tilts): the per-frame results, and its error for a
    tilted box with periodic axes."""
    frames = read(D6 / "traj.dump.gz")[:30]
    tilted = [dataclasses.replace(f, tilt=np.array([0.0, 0.0, 0.0])) for f in frames]
    cfg = sidecar_config(D6)
    assert_same(by_block(cfg, tilted, "all"), per_frame(cfg, tilted))
    bad = [dataclasses.replace(f, tilt=np.array([1e-4, 0.0, 0.0])) for f in frames]
    assert any(frames[0].periodic)
    with pytest.raises(CollisioError, match="triclinic box") as by_frame:
        per_frame(cfg, bad)
    with pytest.raises(CollisioError, match="triclinic box") as in_block:
        by_block(cfg, bad, "all")
    assert str(in_block.value) == str(by_frame.value)
