"""The pandas-free route of the projections: tables as column mappings.

The numpy code that replaced ``sort_values``, ``merge_asof``, ``merge`` and
``concat`` on the analyze path is checked here against those pandas calls (the
code of the projections before it, kept here as the twins), on random tables
with ties, duplicates and missing keys; and every projection that takes a
table gives the same numbers for a DataFrame and for its columns, returning
the kind of table it was given.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from conftest import DT, XC, D, make_attrs

from collisio.observables import FlowIntervals, Window, analyze_tables_plain, clog_intervals
from collisio.observables._tables import column_names, is_dataframe, like, n_rows
from collisio.observables.collisions import (
    _latest_rows,
    _left_join,
    select_collisions,
    select_collisions_by_segment,
    window_contact_durations,
)
from collisio.observables.janssen import (
    janssen_profile,
    wall_force_columns,
    wall_forces_from_frames,
)
from collisio.observables.kinematics import outlet_cell_speeds, sample_series
from collisio.observables.window import RunGeometry


def columns(df: pd.DataFrame) -> dict[str, np.ndarray]:
    return {c: df[c].to_numpy() for c in df.columns}


def same_table(a, b) -> None:
    """Two tables (any kinds) with the same columns, dtypes and values, exactly."""
    assert column_names(a) == column_names(b)
    assert n_rows(a) == n_rows(b)
    for c in column_names(a):
        x, y = np.asarray(a[c]), np.asarray(b[c])
        assert x.dtype == y.dtype, c
        assert x.tobytes() == y.tobytes() if x.dtype != object else list(x) == list(y), c


def random_begin(rng, n, n_ids=12, n_steps=15) -> pd.DataFrame:
    """``contact_begin`` rows with many ties in (step, i, j) and in step."""
    i = rng.integers(0, n_ids, n)
    j = i + rng.integers(1, 4, n)
    step = rng.integers(0, n_steps, n) * 10
    return pd.DataFrame({
        "step": step.astype(np.int64), "time": step * DT, "i": i.astype(np.int64),
        "j": j.astype(np.int64),
        "cx": XC + rng.uniform(-D, D, n), "cy": rng.uniform(0, 1.1e-3, n),
        "cz": rng.uniform(-1e-3, 2 * D, n), "overlap": rng.uniform(0, 1e-7, n),
        "vn": np.arange(n, dtype=np.float64),  # tells the tied rows apart
        "flags": rng.choice(np.array([0, 0, 0, 1, 2, 3], dtype=np.int64), n),
    })


def random_samples(rng, n_ids=14, steps=(0, 30, 60, 90, 120), dup=5) -> pd.DataFrame:
    """Samples of some ids at some steps, in shuffled order, with a few duplicated rows."""
    rows = [(s, k) for s in steps for k in range(n_ids) if rng.random() < 0.8]
    rows += [rows[k] for k in rng.integers(0, len(rows), dup)]
    rows = [rows[k] for k in rng.permutation(len(rows))]
    st = np.array([r[0] for r in rows], dtype=np.int64)
    ids = np.array([r[1] for r in rows], dtype=np.int64)
    n = st.size
    return pd.DataFrame({"step": st, "time": st * DT, "id": ids,
                         "x": XC + rng.uniform(-D, D, n), "y": rng.uniform(0, 1.1e-3, n),
                         "z": rng.uniform(-1e-3, 2 * D, n), "vx": rng.normal(size=n),
                         "vy": rng.normal(size=n), "vz": rng.normal(size=n),
                         "radius": np.full(n, 5e-4)})


# --- the pandas twins (the projections' former code) ---------------------------------


def centres_inside_pandas(events, samples, box):
    xyz = ["x", "y", "z"] if box.is_3d else ["x", "z"]
    smp = samples[["step", "id", *xyz]].sort_values("step", kind="stable")
    ev = events[["step", "i", "j"]].reset_index(drop=True)
    ev["_row"] = np.arange(len(ev))
    ev = ev.sort_values("step", kind="stable")
    inside = np.zeros(len(ev), dtype=bool)
    for col in ("i", "j"):
        merged = pd.merge_asof(
            ev, smp.rename(columns={"id": col}), on="step", by=col, direction="backward"
        )
        ok = box.contains(merged["x"].to_numpy(), merged["z"].to_numpy(),
                          merged["y"].to_numpy() if box.is_3d else None)
        inside[merged["_row"].to_numpy()] |= ok
    return inside


def durations_pandas(end, counted):
    keys = counted[["step", "i", "j"]].rename(columns={"step": "begin_step"})
    merged = keys.merge(
        end[["i", "j", "begin_step", "duration"]], on=["i", "j", "begin_step"], how="left"
    )
    dur = merged["duration"].to_numpy(np.float64)
    finished = np.isfinite(dur)
    return dur[finished], int((~finished).sum())


# --- the numpy replacements ------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_latest_rows_are_merge_asof_backward_by_id(seed):
    rng = np.random.default_rng(seed)
    smp = random_samples(rng)
    smp["row"] = np.arange(len(smp))
    n = 200
    ev = pd.DataFrame({"step": rng.integers(-10, 140, n).astype(np.int64),
                       "id": rng.integers(-1, 17, n).astype(np.int64)})  # some unknown ids
    ev["_order"] = np.arange(n)
    ref = pd.merge_asof(ev.sort_values("step", kind="stable"),
                        smp[["step", "id", "row"]].sort_values("step", kind="stable"),
                        on="step", by="id", direction="backward").sort_values("_order")
    expect = ref["row"].fillna(-1).to_numpy(np.int64)
    got = _latest_rows(ev["step"].to_numpy(), ev["id"].to_numpy(), smp["step"].to_numpy(),
                       smp["id"].to_numpy())
    assert (expect >= 0).any() and (expect < 0).any()
    np.testing.assert_array_equal(got, expect)


def test_latest_rows_of_nothing():
    e = np.empty(0, np.int64)
    assert _latest_rows(np.array([5]), np.array([1]), e, e).tolist() == [-1]
    assert _latest_rows(e, e, np.array([5]), np.array([1])).tolist() == []


@pytest.mark.parametrize("seed", range(6))
def test_left_join_is_a_pandas_left_merge(seed):
    rng = np.random.default_rng(seed)
    n, m = 150, 120
    left = pd.DataFrame({"a": rng.integers(0, 4, n), "b": rng.integers(0, 5, n),
                         "c": rng.integers(0, 3, n) * 10})
    right = pd.DataFrame({"a": rng.integers(0, 4, m), "b": rng.integers(0, 5, m),
                          "c": rng.integers(0, 3, m) * 10, "row": np.arange(m)})
    ref = left.merge(right, on=["a", "b", "c"], how="left")
    got = _left_join([left[c].to_numpy() for c in "abc"], [right[c].to_numpy() for c in "abc"])
    assert ref["row"].isna().any() and right.duplicated(["a", "b", "c"]).any()
    np.testing.assert_array_equal(got, ref["row"].fillna(-1).to_numpy(np.int64))


@pytest.mark.parametrize("seed", range(4))
def test_contact_durations_equal_the_pandas_merge(seed):
    rng = np.random.default_rng(seed)
    counted = random_begin(rng, 80).drop_duplicates(["step", "i", "j"])
    pick = counted.sample(frac=0.7, random_state=seed)
    end = pd.DataFrame({"step": pick["step"] + 20, "i": pick["i"], "j": pick["j"],
                        "begin_step": pick["step"], "duration": rng.uniform(1e-5, 1e-3,
                                                                            len(pick))})
    end = pd.concat([end, end.iloc[:3].assign(duration=[np.nan, 2e-3, 3e-3])],  # a
                    ignore_index=True).sample(frac=1.0, random_state=seed)    # duplicate
    expect = durations_pandas(end, counted)
    for e, c in ((end, counted), (columns(end), columns(counted))):
        got = window_contact_durations(e, c)
        assert got[1] == expect[1]
        assert got[0].tobytes() == expect[0].tobytes()  # same values, same order


@pytest.mark.parametrize("rule", ["contact", "centre"])
@pytest.mark.parametrize("seed", range(4))
def test_selection_of_columns_equals_that_of_the_dataframe(rule, seed):
    rng = np.random.default_rng(seed)
    begin = random_begin(rng, 400)
    samples = random_samples(rng)
    geo = RunGeometry(D, XC, 0.0, 1e-3, 2500.0, DT)
    box = Window(rule=rule).resolve(geo)
    iv = FlowIntervals(0, 140, np.array([40], np.int64), np.array([70], np.int64), False)
    # the former selection: pandas' boolean indexing and stable sort
    ref = select_collisions(begin, box, iv, samples=samples)
    if rule == "centre":
        inside = centres_inside_pandas(begin, samples, box)
    else:
        inside = box.contains(begin["cx"].to_numpy(), begin["cz"].to_numpy())
    keep = (inside & iv.is_flowing(begin["step"].to_numpy())
            & ((begin["flags"].to_numpy() & 2) == 0))
    expect = begin[keep].sort_values(["step", "i", "j"], kind="stable").reset_index(drop=True)
    assert is_dataframe(ref.events)
    pd.testing.assert_frame_equal(ref.events, expect, check_exact=True)
    assert ref.n_in_window == int(inside.sum()) > 0
    got = select_collisions(columns(begin), box, iv, samples=columns(samples))
    assert isinstance(got.events, dict)
    same_table(got.events, ref.events)
    assert (got.n_in_window, got.n_clogged, got.n_flagged_excluded, got.n_after_gap) == \
        (ref.n_in_window, ref.n_clogged, ref.n_flagged_excluded, ref.n_after_gap)
    # segment by segment, as DataFrames and as columns
    cuts = [0, 100, 100, 250, 400]
    end = pd.DataFrame({"i": begin["i"], "j": begin["j"], "begin_step": begin["step"],
                        "duration": begin["vn"] * 1e-5})
    segs = [(begin.iloc[a:b], end.iloc[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    sel_df, ends_df = select_collisions_by_segment(segs, box, iv, samples=samples)
    sel_np, ends_np = select_collisions_by_segment(
        [(columns(b), columns(e)) for b, e in segs], box, iv, samples=columns(samples))
    pd.testing.assert_frame_equal(sel_df.events, expect, check_exact=True)
    assert is_dataframe(ends_df) and isinstance(ends_np, dict)
    same_table(sel_np.events, expect)
    same_table(ends_np, ends_df)
    got = window_contact_durations(ends_np, sel_np.events)
    ref_d = durations_pandas(ends_df, expect)
    assert got[0].tobytes() == ref_d[0].tobytes() and got[1] == ref_d[1]


def test_an_empty_selection_keeps_the_kind_and_dtypes():
    rng = np.random.default_rng(1)
    begin = random_begin(rng, 10)
    box = Window().resolve(RunGeometry(D, XC, 0.0, 1e-3, 2500.0, DT))
    iv = FlowIntervals(0, 1, np.empty(0, np.int64), np.empty(0, np.int64), False)  # no flow
    for table in (begin, columns(begin)):
        sel, ends = select_collisions_by_segment([(table, None)], box, iv)
        assert n_rows(sel.events) == 0 and ends is None
        assert is_dataframe(sel.events) == is_dataframe(table)
        assert column_names(sel.events) == list(begin.columns)
        assert np.asarray(sel.events["i"]).dtype == np.int64
    sel, ends = select_collisions_by_segment([], box, iv)  # no segment at all: a DataFrame
    assert is_dataframe(sel.events) and ends is None


def test_clog_intervals_of_columns_names_or_codes_equal_those_of_the_dataframe():
    rows = [(100, "clog_start", "trajectory"), (150, "clog_start", "sidecar"),
            (300, "arch_removal", "trajectory"), (300, "clog_end", "sidecar"),
            (500, "clog_start", "sidecar"), (500, "clog_end", "sidecar"),
            (800, "clog_start", "trajectory")]
    df = pd.DataFrame(rows, columns=["step", "kind", "source"])
    ref = clog_intervals(df, 0, 1000)
    codes = {"step": df["step"].to_numpy(),
             "kind": np.array([["clog_start", "clog_end", "arch_removal"].index(k)
                               for k in df["kind"]], dtype=np.int8)}
    for flow in (columns(df), codes):
        got = clog_intervals(flow, 0, 1000)
        assert got.starts.tolist() == ref.starts.tolist() == [100, 500, 800]
        assert got.ends.tolist() == ref.ends.tolist() == [300, 500, 1000]
        assert got.open_end is ref.open_end is True
    with pytest.raises(Exception, match=r"unknown kind\(s\) \['jam'\]"):
        clog_intervals({"step": np.array([1]), "kind": np.array(["jam"], dtype=object)}, 0, 9)
    with pytest.raises(Exception, match="kind codes must be"):
        clog_intervals({"step": np.array([1]), "kind": np.array([3], np.int8)}, 0, 9)


def test_samples_of_columns_equal_those_of_the_dataframe():
    rng = np.random.default_rng(3)
    smp = random_samples(rng)
    box = Window().resolve(RunGeometry(D, XC, 0.0, 1e-3, 2500.0, DT))
    ref, got = sample_series(smp, box), sample_series(columns(smp), box)
    for a, b in ((ref.steps, got.steps), (ref.phi, got.phi), (ref.vz_mean, got.vz_mean),
                 (ref.n_in_window, got.n_in_window)):
        assert a.tobytes() == b.tobytes()
    expect = smp.loc[box.contains(smp["x"].to_numpy(), smp["z"].to_numpy()),
                     ["step", "vx", "vy", "vz"]].reset_index(drop=True)
    pd.testing.assert_frame_equal(ref.in_window, expect, check_exact=True)
    assert isinstance(got.in_window, dict)
    same_table(got.in_window, expect)
    for a, b in zip(outlet_cell_speeds(smp, XC, 0.0, 1e-3),
                    outlet_cell_speeds(columns(smp), XC, 0.0, 1e-3), strict=True):
        assert a.tobytes() == b.tobytes()


def test_wall_force_columns_are_the_table_and_project_alike():
    import json

    from datafiles import D6_FLOW_SIDECAR, D6_FLOW_WALLS

    from collisio.readers import open_dump

    first = json.loads(D6_FLOW_SIDECAR.read_text())["stages"]["open_step"]
    cols = wall_force_columns(open_dump([str(D6_FLOW_WALLS)]), first_step=first)
    table = wall_forces_from_frames(open_dump([str(D6_FLOW_WALLS)]), first_step=first)
    assert is_dataframe(table) and isinstance(cols, dict) and n_rows(cols) > 0
    same_table(cols, table)
    edges = np.arange(0.0, 0.03, 1e-3)
    for a, b in zip(janssen_profile(table, edges), janssen_profile(cols, edges), strict=True):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    empty = wall_force_columns([])
    assert {c: a.dtype for c, a in empty.items()} == {c: table[c].dtype for c in table.columns}
    same_table(like(None, empty), wall_forces_from_frames([]))


def test_analysis_of_columns_equals_that_of_dataframes(scripted):
    """Every table as columns: the same dataset, variable by variable and attribute."""
    tables, attrs = scripted
    rng = np.random.default_rng(5)
    begin = tables["contact_begin"]
    n_exit = 300
    exit_steps = rng.integers(0, 1000, n_exit) * 10  # unsorted, with ties
    tables = {
        **tables,
        "samples": random_samples(rng, steps=tuple(range(0, 10001, 500))),
        "contact_end": pd.DataFrame({
            "step": begin["step"] + 30, "time": (begin["step"] + 30) * DT, "i": begin["i"],
            "j": begin["j"], "begin_step": begin["step"],
            "duration": rng.uniform(1e-5, 1e-3, len(begin)), "peak_overlap": 1e-7,
            "flags": 0}).iloc[1:],  # one contact unfinished
        "exit": pd.DataFrame({
            "step": exit_steps.astype(np.int64), "time": exit_steps * DT,
            "id": np.arange(n_exit, dtype=np.int64),
            "x": XC + rng.uniform(-D / 2, D / 2, n_exit), "y": 0.0, "z": -1e-4, "vx": 0.0,
            "vy": 0.0, "vz": -rng.uniform(0.1, 0.3, n_exit)}),
        "wall_forces": pd.DataFrame({"step": np.repeat([0, 10, 20], 4).astype(np.int64),
                                     "id": np.tile(np.arange(4), 3).astype(np.int64),
                                     "z": rng.uniform(0, 5e-3, 12),
                                     "fx": rng.uniform(0, 1e-3, 12)}),
    }
    for window in (Window(), Window(rule="centre")):
        a = analyze_tables_plain(tables, attrs, window=window)
        b = analyze_tables_plain({k: columns(v) for k, v in tables.items()}, attrs,
                                 window=window)
        assert int(a["collisions_in_window"].values) > 0
        assert float(a["v_c_m_per_s"].values) > 0
        assert np.isfinite(a["mean_contact_duration_s"].values)
        assert "janssen_force" in a
        assert list(a.data_vars) == list(b.data_vars) and list(a.coords) == list(b.coords)
        for name in [*a.data_vars, *a.coords]:
            assert a[name].dims == b[name].dims and a[name].attrs == b[name].attrs, name
            assert np.asarray(a[name].values).tobytes() == \
                np.asarray(b[name].values).tobytes(), name
        assert {k: v for k, v in a.attrs.items() if k != "created"} == \
            {k: v for k, v in b.attrs.items() if k != "created"}
        assert make_attrs()["dt"] == attrs["dt"]
