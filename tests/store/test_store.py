"""The event store: round trips, one writer, resume and crash safety."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from events.gas import gas_frames

from collisio.errors import StoreError
from collisio.schema import TABLES
from collisio.store import EventStore
from collisio.workflows.extraction import extract
from store._writer import GAS, OPTS

WRITER = Path(__file__).with_name("_writer.py")
N_FRAMES = 60


def tables(path) -> dict[str, pd.DataFrame]:
    st = EventStore.open(path)
    return {name: st.table(name) for name in TABLES}


def file_hashes(path) -> dict[str, str]:
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(Path(path).iterdir()) if f.name != "lock"}


def assert_same_store(a, b) -> None:
    ta, tb = tables(a), tables(b)
    for name in TABLES:
        pd.testing.assert_frame_equal(ta[name], tb[name], check_exact=True, obj=name)
    sa, sb = EventStore.open(a), EventStore.open(b)
    assert sa.attrs == sb.attrs
    assert [s["rows"] for s in sa.segments] == [s["rows"] for s in sb.segments]
    assert sa.checkpoint().keys() == sb.checkpoint().keys()
    for k, v in sa.checkpoint().items():
        np.testing.assert_array_equal(v, sb.checkpoint()[k])


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("ref") / "store"
    extract(gas_frames(N_FRAMES, **GAS), path, **OPTS)
    return path


def test_round_trip_pandas_and_xarray(reference):
    st = EventStore.open(reference)
    b = st.table("contact_begin")
    assert list(b.columns) == [c for c, *_ in TABLES["contact_begin"]]
    assert len(b) > 1000 and (b["i"] < b["j"]).all()
    assert b.attrs["units"]["overlap"] == "m"
    assert st.attrs["n_frames"] == N_FRAMES and st.attrs["n_segments"] == 10
    assert st.attrs["first_step"] == 0 and st.attrs["last_step"] == (N_FRAMES - 1) * 20
    ds = st.to_xarray()
    assert ds.sizes["contact_begin"] == len(b)
    assert ds["contact_begin_overlap"].attrs["units"] == "m"
    np.testing.assert_array_equal(ds["contact_begin_i"].values, b["i"].values)
    assert ds.attrs["dt"] == 1e-5
    # every begin of a pair precedes its end, and the per-frame counts add up
    fr = st.table("frames")
    e = st.table("contact_end")
    ncont = fr["ncontacts"].values
    nb = b.groupby("step").size().reindex(fr["step"], fill_value=0).values
    ne = e.groupby("step").size().reindex(fr["step"], fill_value=0).values
    np.testing.assert_array_equal(ncont[1:], ncont[:-1] + nb[1:] - ne[1:])


def test_read_only_store_refuses_writes(reference):
    st = EventStore.open(reference)
    with pytest.raises(StoreError, match="read-only"):
        st.commit({}, {}, first_step=0, last_step=0, n_frames=0)
    with pytest.raises(StoreError, match="not an event store"):
        EventStore.open(reference.parent / "nothing-here")


def test_second_writer_refused(tmp_path):
    path = tmp_path / "s"
    with EventStore.open(path, "a"):
        with pytest.raises(StoreError, match=r"being written by another process \(pid \d+\)"):
            EventStore.open(path, "a")
        code = ("import sys; from collisio.store import EventStore\n"
                "from collisio.errors import StoreError\n"
                "try:\n    EventStore.open(sys.argv[1], 'a')\n"
                "except StoreError as e:\n    print(e); sys.exit(3)\n")
        out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 3 and f"pid {os.getpid()}" in out.stdout
    EventStore.open(path, "a").close()  # released


def test_resume_on_grown_input_equals_from_scratch(tmp_path, reference):
    path = tmp_path / "grown"
    frames = gas_frames(N_FRAMES, **GAS)
    r1 = extract(frames[:23], path, **OPTS)
    assert r1["frames"] == 23
    r2 = extract(frames, path, **OPTS)
    assert r2 == {**r2, "frames": N_FRAMES - 23, "skipped": 23}
    ta, tb = tables(path), tables(reference)
    for name in TABLES:
        pd.testing.assert_frame_equal(ta[name], tb[name], check_exact=True, obj=name)
    r3 = extract(frames, path, **OPTS)  # nothing new
    assert r3["frames"] == 0 and r3["skipped"] == N_FRAMES


def test_other_parameters_refused(tmp_path):
    path = tmp_path / "p"
    frames = gas_frames(8, **GAS)
    extract(frames[:4], path, **OPTS)
    with pytest.raises(StoreError, match="sample_every"):
        extract(frames, path, **{**OPTS, "sample_every": 3})


def test_orphan_segment_is_discarded(tmp_path, reference):
    path = tmp_path / "o"
    frames = gas_frames(N_FRAMES, **GAS)
    extract(frames[:12], path, **OPTS)
    # a crash between the segment rename and the manifest rename leaves an orphan
    (path / "seg-000002.nc").write_bytes(b"garbage from a crashed writer")
    (path / ".seg-000003.nc.tmp-999").write_bytes(b"half a file")
    extract(frames, path, **OPTS)
    assert not list(path.glob(".*tmp*"))
    assert_same_store(path, reference)
    assert file_hashes(path) == file_hashes(reference)


def _run_writer(path, pause):
    return subprocess.Popen([sys.executable, str(WRITER), str(path), str(N_FRAMES), str(pause)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _segments(path) -> int:
    try:
        return len(json.loads((path / "manifest.json").read_text())["segments"])
    except (OSError, ValueError):
        return 0


@pytest.mark.slow
def test_kill_9_anywhere_then_resume_is_identical(tmp_path, reference):
    path = tmp_path / "killed"
    rng = np.random.default_rng(11)
    kills = 0
    for target in (1, 4, 7):
        proc = _run_writer(path, pause=0.01)
        deadline = time.monotonic() + 120
        while _segments(path) < target and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(float(rng.uniform(0, 0.06)))  # somewhere inside the next segment
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
        assert proc.returncode in (-signal.SIGKILL, 0), proc.stderr.read().decode()
        assert _segments(path) < 10 or proc.returncode == 0
    assert kills >= 2
    assert _segments(path) < 10  # the last kill left the store unfinished
    proc = _run_writer(path, pause=0.0)
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()
    assert_same_store(path, reference)
    assert file_hashes(path) == file_hashes(reference)  # byte for byte


def test_clear_is_crash_safe_and_store_reusable(tmp_path):
    path = tmp_path / "c"
    frames = gas_frames(8, **GAS)
    extract(frames, path, **OPTS)
    with EventStore.open(path, "a") as st:
        st.clear()
        assert st.is_empty and not list(path.glob("seg-*"))
    assert EventStore.open(path).attrs["n_frames"] == 0
    r = extract(frames, path, **OPTS)
    assert r["frames"] == 8 and EventStore.open(path).attrs["n_segments"] == 2


def test_open_refuses_foreign_folders_and_bad_modes(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "notes.txt").write_text("not a store")
    with pytest.raises(StoreError, match="not empty and is not an event store"):
        EventStore.open(tmp_path / "data", "a")
    (tmp_path / "file").write_text("x")
    with pytest.raises(StoreError, match="not a folder"):
        EventStore.open(tmp_path / "file", "a")
    with pytest.raises(StoreError, match="mode must be"):
        EventStore.open(tmp_path / "s", "w")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "manifest.json").write_text("{not json")
    with pytest.raises(StoreError, match="unreadable manifest"):
        EventStore.open(tmp_path / "bad")


def test_consolidated_cache_is_the_segments_and_follows_the_store(tmp_path, reference,
                                                                  monkeypatch):
    path, cache = tmp_path / "c", tmp_path / "tables.npz"
    frames = gas_frames(N_FRAMES, **GAS)
    extract(frames[:23], path, **OPTS)
    st = EventStore.open(path)
    direct = st.tables(*TABLES)
    cached = st.tables(*TABLES, cache=cache)  # cold: read from the segments, written
    assert cache.is_file()
    for name in TABLES:
        pd.testing.assert_frame_equal(cached[name], direct[name], check_exact=True, obj=name)
        assert cached[name].attrs == direct[name].attrs
    with np.load(cache) as npz:
        assert str(npz["key"]) == st.fingerprint()

    def _no_segments(self, names):
        raise AssertionError("the segments were read")

    with monkeypatch.context() as m:
        m.setattr(EventStore, "_read_segments", _no_segments)
        warm = st.tables("exit", "flow", cache=cache)  # warm: only the cache is read
        with pytest.raises(AssertionError, match="segments were read"):
            st.tables("exit")  # (the patch is in force)
    assert list(warm) == ["exit", "flow"]
    for name in ("exit", "flow"):
        pd.testing.assert_frame_equal(warm[name], direct[name], check_exact=True, obj=name)
    # the store grows: the cache is stale, the tables are the grown store's
    extract(frames, path, **OPTS)
    grown = EventStore.open(path)
    assert grown.fingerprint() != st.fingerprint()
    after = grown.tables(*TABLES, cache=cache)
    ref = tables(reference)
    for name in TABLES:
        pd.testing.assert_frame_equal(after[name], ref[name], check_exact=True, obj=name)
    with np.load(cache) as npz:
        assert str(npz["key"]) == grown.fingerprint()
    # an unreadable cache is rebuilt; an unknown table is refused either way
    cache.write_bytes(b"not a zip file")
    again = grown.tables("contact_begin", cache=cache)["contact_begin"]
    pd.testing.assert_frame_equal(again, ref["contact_begin"], check_exact=True)
    with pytest.raises(StoreError, match="no table 'nope'"):
        grown.tables("nope", cache=cache)
    assert not [f for f in tmp_path.iterdir() if ".tmp-" in f.name]


def test_fingerprint_changes_when_a_segment_file_changes(tmp_path):
    path = tmp_path / "f"
    extract(gas_frames(8, **GAS), path, **OPTS)
    st = EventStore.open(path)
    before = st.fingerprint()
    seg = path / st.segments[0]["file"]
    s = os.stat(seg)
    os.utime(seg, ns=(s.st_atime_ns, s.st_mtime_ns + 10**9))
    assert EventStore.open(path).fingerprint() != before
    seg.unlink()
    with pytest.raises(StoreError, match="missing"):
        EventStore.open(path).fingerprint()


def test_selected_columns_are_the_full_tables_columns(tmp_path, reference):
    st = EventStore.open(reference)
    full = st.tables(*TABLES)
    pick = {"contact_begin": ("cz", "step", "i"), "flow": ("step",)}
    cache = tmp_path / "t.npz"
    for source in (None, cache, cache):  # the segments, a cold cache, a warm cache
        some = st.tables("contact_begin", "flow", "exit", cache=source, columns=pick)
        assert list(some["contact_begin"].columns) == ["step", "i", "cz"]  # schema order
        pd.testing.assert_frame_equal(some["contact_begin"],
                                      full["contact_begin"][["step", "i", "cz"]],
                                      check_exact=True)
        assert some["contact_begin"].attrs["units"] == {"step": "1", "i": "1", "cz": "m"}
        assert list(some["flow"].columns) == ["step"]
        pd.testing.assert_frame_equal(some["exit"], full["exit"], check_exact=True)
    with pytest.raises(StoreError, match=r"table 'exit' has no column\(s\) \['nope'\]"):
        st.tables("exit", columns={"exit": ("x", "nope")})
    with pytest.raises(StoreError, match="no table 'nada'"):
        st.tables("exit", columns={"nada": ("x",)})


def test_segments_concatenate_to_the_tables_and_project_alike(reference):
    """``iter_segments`` yields the tables one segment at a time (concatenated: the
    tables); the projection reduced segment by segment equals the whole-table one,
    bit for bit, for both window rules and with flagged events counted or not."""
    from collisio.observables import Window, analyze_plain
    from collisio.observables.dataset import analyze_tables_plain
    from collisio.schema import TABLE_NAMES as USED

    st = EventStore.open(reference)
    assert len(st.segments) == N_FRAMES // OPTS["segment_frames"]
    whole = st.tables(*TABLES)
    parts = list(st.iter_segments(*TABLES))
    assert len(parts) == len(st.segments)
    for name in TABLES:
        joined = pd.concat([p[name] for p in parts], ignore_index=True)
        pd.testing.assert_frame_equal(joined, whole[name], check_exact=True, obj=name)
    geo = {"outlet_width": 0.004, "outlet_center_x": 0.01, "base_z": 0.001,
           "diameter": 0.001, "density": 2500.0, "friction": 0.5}
    for window, flagged in ((Window(height=0.02), False), (Window(height=0.02), True),
                            (Window(height=0.02, rule="centre"), False)):
        a = analyze_plain(st, window=window, include_flagged=flagged, **geo)
        b = analyze_tables_plain({n: whole[n] for n in USED}, dict(st.attrs), window=window,
                                 include_flagged=flagged, **geo)
        assert int(a["collisions_in_window"].values) > 0
        assert set(a) == set(b)
        for v in a:
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)
        assert {k: v for k, v in a.attrs.items() if k != "created"} == \
            {k: v for k, v in b.attrs.items() if k != "created"}


def test_manifest_and_fingerprint_are_the_plain_json_encodings(tmp_path):
    """The attrs are encoded once a store, not at every commit: the manifest is still,
    byte for byte, the sorted compact ``json.dumps`` of its content, and ``fingerprint()``
    the sorted ``json.dumps`` of the store version, attrs and segments."""
    inputs = [{"path": f"/data/dump{k}.liggghts", "size": 10000 + k, "head_bytes": 10000 + k,
               "head_sha256": hashlib.sha256(str(k).encode()).hexdigest()} for k in range(300)]
    path = tmp_path / "s"
    opts = {**OPTS, "geometry": {"base_z": 0.001, "name": "s\u00e9lo \u2603", "w": 0.1 + 0.2}}
    extract(gas_frames(n_frames=30, n=200), path, inputs=inputs, **{**opts, "segment_frames": 10})
    with EventStore.open(path, "a") as st:
        for _ in range(2):  # the second time from the encoding kept by the first
            text = (path / "manifest.json").read_text()
            manifest = json.loads(text)
            assert len(manifest["segments"]) == 3 and manifest["attrs"]["inputs"] == inputs
            assert text == json.dumps(manifest, sort_keys=True, separators=(",", ":")) + "\n"
            segs = [{**s, "size": (path / s["file"]).stat().st_size,
                     "mtime_ns": (path / s["file"]).stat().st_mtime_ns}
                    for s in manifest["segments"]]
            assert st.fingerprint() == json.dumps(
                {"path": str(path.resolve()), "store_version": manifest["store_version"],
                 "attrs": manifest["attrs"], "segments": segs}, sort_keys=True)
            st.set_attrs({**manifest["attrs"], "inputs": inputs[:-1]})  # rewritten
            inputs = inputs[:-1]
            assert json.loads((path / "manifest.json").read_text())["attrs"]["inputs"] == inputs
        st.clear()
        assert (path / "manifest.json").read_text() == (
            '{"attrs":null,"segments":[],"store_version":1}\n')


@pytest.mark.parametrize("obj", [
    {}, {"b": 1, "a": [1.5, None, True, "x\u00e9\n"], "c": {"z": {}, "y": [[]]}},
    {"attrs": {"k": float("nan"), "j": -0.0, "i": 1e300}, "segments": [{"f": 1}], "v": 2},
])
@pytest.mark.parametrize("separators", [(",", ":"), (", ", ": ")])
def test_dumps_sorted_is_json_dumps(obj, separators):
    from collisio.store.eventstore import _dumps_sorted

    want = json.dumps(obj, sort_keys=True, separators=separators)
    assert _dumps_sorted(obj, separators, {}) == want
    for key in obj:  # a value given encoded is spliced in as it is
        enc = json.dumps(obj[key], sort_keys=True, separators=separators)
        assert _dumps_sorted(obj, separators, {key: enc}) == want


def test_arrays_are_the_tables_columns_without_pandas(tmp_path, reference):
    """``arrays`` and ``iter_segment_arrays`` (the projection's pandas-free reads) hold
    the columns of ``tables`` and ``iter_segments``: same names, order, dtypes, values;
    ``flow.kind``/``source`` as their names; from the segments and from the cache."""
    st = EventStore.open(reference)
    full = st.tables(*TABLES)
    cache = tmp_path / "t.npz"

    def same(cols, df, name):
        assert isinstance(cols, dict) and list(cols) == list(df.columns), name
        for c, a in cols.items():
            assert isinstance(a, np.ndarray), (name, c)
            b = df[c].to_numpy()
            if name == "flow" and c in ("kind", "source"):
                assert a.dtype == object and list(a) == list(b), (name, c)
            else:
                assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (name, c)

    for source in (None, cache, cache):  # the segments, a cold cache, a warm cache
        arrays = st.arrays(*TABLES, cache=source)
        assert list(arrays) == list(TABLES)
        for name in TABLES:
            same(arrays[name], full[name], name)
    pick = {"contact_begin": ("cz", "step", "i")}
    same(st.arrays("contact_begin", columns=pick)["contact_begin"],
         full["contact_begin"][["step", "i", "cz"]], "contact_begin")
    parts = list(st.iter_segments(*TABLES))
    arrays = list(st.iter_segment_arrays(*TABLES))
    assert len(arrays) == len(parts) == len(st.segments)
    for seg_a, seg_p in zip(arrays, parts, strict=True):
        for name in TABLES:
            same(seg_a[name], seg_p[name], name)
    # a flow table with rows: the codes become the names, as in the DataFrame
    codes = {"step": np.array([5, 9], np.int64), "time": np.array([0.5, 0.9]),
             "kind": np.array([0, 2], np.int8), "source": np.array([1, 0], np.int8)}
    named = EventStore._named("flow", codes)
    assert list(named["kind"]) == ["clog_start", "arch_removal"]
    assert list(named["source"]) == ["sidecar", "trajectory"]
    assert codes["kind"].dtype == np.int8  # the input is not changed
    same(named, EventStore._frame("flow", codes), "flow")
    with pytest.raises(StoreError, match=r"table 'exit' has no column\(s\) \['nope'\]"):
        st.arrays("exit", columns={"exit": ("x", "nope")})
