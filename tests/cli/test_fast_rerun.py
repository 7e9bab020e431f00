"""The fast ``collisio analyze`` re-run: same numbers and files, fewer imports, less work.

- the moments (bit for bit), the KS distance and the chi-square quantile the
  observables compute without scipy match ``scipy.stats`` (brute-force twins);
- :class:`PlainDataset.to_netcdf` writes the file xarray writes (dims, variables,
  dtypes, attrs, CF coordinates, fill values, values), and xarray reads it back
  identical;
- a re-run imports neither xarray, dask, distributed nor scipy, and reads the
  store's small tables from ``OUT/tables.npz`` (the contact tables, the bulk,
  are streamed from the segments and have no second copy);
- an unchanged re-run rewrites nothing; the dumps' diameter is remembered only
  for unchanged dumps.

Input: the real LIGGGHTS dump of ``test_analyze.py`` (30 particles, 30 frames).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from scipy import stats
from scipy.special import chdtri, ndtr

from collisio.cli.main import cli
from collisio.observables import PlainDataset, Window, analyze_plain
from collisio.observables._special import CHI2_QUANTILE_99, chi2_upper_quantile, normal_cdf
from collisio.observables.kinematics import _ks_normal, _moment_shape
from collisio.store import EventStore
from collisio.workflows.run import SUMMARY_NAME, known_dump_diameter

DUMP = (Path(__file__).parents[1] / "readers" / "data" / "liggghts_small"
        / "multi_scaled_15g.liggghts")
FLAGS = ["--dt", "1e-5", "--outlet-width", "0.003", "--outlet-center", "0.005", "--base-z",
         "0", "--density", "2500", "--friction", "0.5", "--sample-every", "1"]


@pytest.fixture(scope="module")
def analyzed(tmp_path_factory):
    """A dump without sidecar (diameter from its radius column) analyzed once into OUT."""
    root = tmp_path_factory.mktemp("fast")
    dump = root / "dump.liggghts"
    shutil.copy(DUMP, dump)
    out = root / "out"
    res = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(out), *FLAGS, "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    return dump, out, json.loads(res.stdout)


@pytest.mark.parametrize("n", [4, 5, 17, 1000])
@pytest.mark.parametrize("law", ["normal", "exponential", "uniform"])
def test_shape_statistics_equal_scipy_stats(n, law):
    rng = np.random.default_rng(n)
    v = getattr(rng, law)(size=n)
    u = (v - v.mean()) / v.std()
    skew, kurt = _moment_shape(u)
    assert skew == stats.skew(u)
    assert kurt == stats.kurtosis(u, fisher=True)
    assert _ks_normal(u) == pytest.approx(stats.kstest(u, "norm").statistic, rel=1e-13,
                                          abs=1e-15)


def test_chi2_quantile_matches_scipy_stats():
    for p in (0.5, 0.9, 0.99, 0.999):
        for k in (*range(1, 70), 150, 400):
            assert chi2_upper_quantile(p, k) == pytest.approx(stats.chi2.ppf(p, k), rel=1e-13)
    with pytest.raises(ValueError, match="0 < p < 1"):
        chi2_upper_quantile(1.0, 3)


def test_chi2_table_is_chdtri_bit_for_bit():
    assert len(CHI2_QUANTILE_99) == 64
    for k in range(1, 65):
        assert CHI2_QUANTILE_99[k - 1] == float(chdtri(k, 1.0 - 0.99)), k
        assert chi2_upper_quantile(0.99, k) == CHI2_QUANTILE_99[k - 1]
    assert chi2_upper_quantile(0.99, 65) == float(chdtri(65, 1.0 - 0.99))  # beyond: scipy


def test_normal_cdf_matches_scipy_special():
    x = np.linspace(-12.0, 12.0, 24001)
    assert np.max(np.abs(normal_cdf(x) - ndtr(x))) <= 4.5e-16
    r = np.random.default_rng(3).normal(scale=3.0, size=100_000)
    assert np.max(np.abs(normal_cdf(r) - ndtr(r))) <= 2.3e-16  # 1 ulp of 1
    assert normal_cdf(np.array([0.0]))[0] == 0.5
    edge = normal_cdf(np.array([np.nan, np.inf, -np.inf, -40.0, 40.0]))
    assert np.isnan(edge[0]) and edge[1:].tolist() == [1.0, 0.0, 0.0, 1.0]
    assert normal_cdf(np.empty(0)).shape == (0,)


def test_block_average_decisions_match_the_scipy_criterion():
    # The same blocking level as the criterion with scipy's quantile, on correlated series.
    from collisio.observables.blocking import block_average

    rng = np.random.default_rng(7)
    for n in (64, 1000, 4096, 30000):
        x = np.cumsum(rng.normal(size=n)) * 0.05 + rng.normal(size=n)
        res = block_average(x)
        levels, cur, terms = [], x, []
        while cur.size >= 2:
            dev = cur - cur.mean()
            var = np.mean(dev * dev)
            terms.append(cur.size * (np.sum(dev[:-1] * dev[1:]) / cur.size / var) ** 2)
            levels.append((cur.size, var))
            half = cur.size // 2
            cur = 0.5 * (cur[0:2 * half:2] + cur[1:2 * half:2])
        tail = np.cumsum(terms[::-1])[::-1]
        chosen = next((j for j in range(len(tail))
                       if tail[j] < stats.chi2.ppf(0.99, len(tail) - j)), len(tail) - 1)
        assert res.block_size == 2**chosen, n
        assert res.stderr == pytest.approx(np.sqrt(levels[chosen][1] / levels[chosen][0]),
                                           rel=1e-12)


def _attrs(obj) -> dict:
    return {k: obj.getncattr(k) for k in obj.ncattrs()}


def _same_attrs(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype, key
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), key


def test_plain_netcdf_is_the_file_xarray_writes(analyzed, tmp_path):
    _, out, _ = analyzed
    with EventStore.open(out / "events") as st:
        plain = analyze_plain(st, window=Window(), outlet_width=0.003, outlet_center_x=0.005,
                              base_z=0.0, density=2500.0, dt=1e-5, friction=0.5)
    assert isinstance(plain, PlainDataset)
    ours, theirs = tmp_path / "plain.nc", tmp_path / "xarray.nc"
    plain.to_netcdf(ours)
    ds = plain.to_xarray()
    ds.to_netcdf(theirs, engine="netcdf4")
    with netCDF4.Dataset(ours) as a, netCDF4.Dataset(theirs) as b:
        assert a.data_model == b.data_model == "NETCDF4"
        assert {k: len(v) for k, v in a.dimensions.items()} == \
            {k: len(v) for k, v in b.dimensions.items()}
        assert list(a.dimensions) == list(b.dimensions)
        assert list(a.variables) == list(b.variables)
        _same_attrs(_attrs(a), _attrs(b))
        for name, va in a.variables.items():
            vb = b.variables[name]
            assert va.dimensions == vb.dimensions, name
            assert va.dtype == vb.dtype, name
            assert va.chunking() == vb.chunking(), name
            assert va.filters() == vb.filters(), name
            _same_attrs(_attrs(va), _attrs(vb))
            x, y = va[...], vb[...]
            assert np.array_equal(np.ma.getdata(x), np.ma.getdata(y),
                                  equal_nan=va.dtype.kind == "f"), name
    with xr.open_dataset(ours) as a, xr.open_dataset(theirs) as b:
        xr.testing.assert_identical(a, b)
        # values and coords as in memory (xarray's own round trip drops the units of
        # CF bounds variables, so attrs are compared file to file above)
        xr.testing.assert_equal(a.load(), ds)
        assert {k: v.attrs for k, v in a.data_vars.items()} == \
            {k: v.attrs for k, v in ds.data_vars.items()}
    # the plain view answers like the dataset
    for name in ("gamma_per_s", "u", "outlet_width"):
        assert plain[name].dims == ds[name].dims
        assert np.array_equal(plain[name].values, ds[name].values, equal_nan=True)
        assert plain[name].attrs == ds[name].attrs
    assert "gamma_per_s" in plain and "no_such" not in plain
    assert plain.attrs == ds.attrs


def test_plain_netcdf_refuses_bad_attrs(tmp_path):
    bad = PlainDataset({"a": ((), np.float64(1.0), {"units": None})}, {}, {})
    with pytest.raises(TypeError, match="attribute 'units' of variable 'a'"):
        bad.to_netcdf(tmp_path / "bad.nc")
    clash = PlainDataset({"a": (("x",), np.zeros(2), {}), "b": (("x",), np.zeros(3), {})}, {}, {})
    with pytest.raises(ValueError, match="dimension 'x' has lengths 2 and 3"):
        clash.to_netcdf(tmp_path / "clash.nc")


def test_rerun_imports_no_xarray_dask_scipy_numba_or_pandas(analyzed, tmp_path):
    dump, out, _ = analyzed
    work = tmp_path / "out"
    shutil.copytree(out, work)
    code = (
        "import sys, json\n"
        "from collisio.cli.main import main\n"
        f"rc = main(['-q', 'analyze', {str(dump)!r}, '-o', {str(work)!r}, *{FLAGS!r},"
        " '--window-height', '0.002', '--json'])\n"
        "heavy = sorted(m for m in ('xarray', 'dask', 'distributed',"
        " 'scipy', 'matplotlib', 'numba', 'pandas')"
        " if m in sys.modules)\n"
        "print(json.dumps({'rc': rc, 'heavy': heavy}), file=sys.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    report = json.loads(proc.stderr.strip().splitlines()[-1])
    assert report == {"rc": 0, "heavy": []}, proc.stderr
    assert json.loads(proc.stdout)["n_frames"] == 30


def test_fresh_analyze_imports_no_pandas(tmp_path):
    """A fresh ``collisio analyze`` (extraction, projection with the Janssen profile of
    the wall dump, every output file) and a replay with the centre rule never import
    pandas: the store is read as numpy columns (``EventStore.arrays``)."""
    from datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

    out = tmp_path / "out"
    base = ["-q", "analyze", str(D6_FLOW_TRAJ), "--sidecar", str(D6_FLOW_SIDECAR), "-o",
            str(out), "--json"]
    code = (
        "import sys, json\n"
        "from collisio.cli.main import main\n"
        f"rc = [main({base!r}), main([*{base!r}, '--window-rule', 'centre'])]\n"
        "print(json.dumps({'rc': rc, 'pandas': 'pandas' in sys.modules}), file=sys.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    report = json.loads(proc.stderr.strip().splitlines()[-1])
    assert report == {"rc": [0, 0], "pandas": False}, proc.stderr
    fresh, centre = (json.loads(line) for line in proc.stdout.strip().splitlines())
    assert fresh["collisions_in_window"] > 0 and centre["collisions_in_window"] > 0
    with netCDF4.Dataset(out / "observables.nc") as ds:
        assert "janssen_force" in ds.variables
        assert ds.getncattr("window_rule") == "centre"


def test_rerun_equals_a_fresh_run(analyzed, tmp_path):
    dump, out, _ = analyzed
    other = ["--window-height", "0.002", "--lag-bins-per-decade", "5"]
    work = tmp_path / "out"
    shutil.copytree(out, work)
    rerun = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(work), *FLAGS, *other,
                                     "--json"])
    fresh = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(tmp_path / "fresh"),
                                     *FLAGS, *other, "--json"])
    assert rerun.exit_code == fresh.exit_code == 0
    assert json.loads(rerun.stdout) == json.loads(fresh.stdout)
    with xr.open_dataset(work / "observables.nc") as a, \
            xr.open_dataset(tmp_path / "fresh" / "observables.nc") as b:
        xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
        assert a.sizes["lag"] == 40


def test_rerun_reads_the_small_tables_from_the_cache_and_streams_the_contacts(
        analyzed, tmp_path, monkeypatch):
    from collisio.workflows.run import TABLES_CACHE_NAME

    dump, out, _ = analyzed
    assert (out / TABLES_CACHE_NAME).is_file()  # written by the first run
    with np.load(out / TABLES_CACHE_NAME) as npz:  # no second copy of the contact tables
        assert not [k for k in npz.files if k.startswith("contact_")], npz.files
        assert "frames.step" in npz.files
    work = tmp_path / "out"
    shutil.copytree(out, work)  # another path: the cache is stale and rebuilt once
    args = ["analyze", str(dump), "-o", str(work), *FLAGS, "--json"]
    first = CliRunner().invoke(cli, [*args, "--window-height", "0.002"])
    assert first.exit_code == 0, first.output

    def _no_segments(self, names):
        raise AssertionError("the segments were read")

    monkeypatch.setattr(EventStore, "_read_segments", _no_segments)
    again = CliRunner().invoke(cli, [*args, "--window-height", "0.0025"])
    assert again.exit_code == 0, (again.output, again.exception)
    monkeypatch.undo()
    fresh = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(tmp_path / "fresh"),
                                     *FLAGS, "--json", "--window-height", "0.0025"])
    assert fresh.exit_code == 0
    assert json.loads(again.stdout) == json.loads(fresh.stdout)
    assert json.loads(again.stdout) != json.loads(first.stdout)  # the window did change


def test_unchanged_rerun_rewrites_nothing(analyzed, tmp_path):
    dump, out, first = analyzed
    work = tmp_path / "out"
    shutil.copytree(out, work)
    files = [work / "observables.nc", work / SUMMARY_NAME]
    before = [os.stat(f).st_mtime_ns for f in files]
    res = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(work), *FLAGS, "--json"])
    assert res.exit_code == 0
    assert json.loads(res.stdout) == first
    assert [os.stat(f).st_mtime_ns for f in files] == before


def test_results_of_other_projection_code_are_projected_again_from_the_store(
        analyzed, tmp_path, monkeypatch):
    import collisio.workflows.run as pipeline

    dump, out, first = analyzed
    work = tmp_path / "out"
    shutil.copytree(out, work)
    summ = json.loads((work / SUMMARY_NAME).read_text())
    assert len(summ["record"]["projections"]) == 16
    summ["record"]["projections"] = "written-by-old"  # as an older collisio would have it
    (work / SUMMARY_NAME).write_text(json.dumps(summ))
    nc = work / "observables.nc"
    before = os.stat(nc).st_mtime_ns

    def _no_extraction(*args, **kwargs):
        raise AssertionError("the events were extracted again")

    monkeypatch.setattr(pipeline, "_extract", _no_extraction)  # the events are replayed
    res = CliRunner().invoke(cli, ["analyze", str(dump), "-o", str(work), *FLAGS, "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    assert os.stat(nc).st_mtime_ns != before  # but the observables are recomputed
    assert json.loads(res.stdout) == first
    again = json.loads((work / SUMMARY_NAME).read_text())
    assert again["record"]["projections"] == json.loads((out / SUMMARY_NAME).read_text())[
        "record"]["projections"]


def test_dump_diameter_is_remembered_for_unchanged_dumps_only(analyzed, tmp_path):
    dump, out, _ = analyzed
    assert json.loads((out / SUMMARY_NAME).read_text())["store"]["dump_diameter"] == 1e-3
    assert known_dump_diameter(out, [str(dump)]) == 1e-3
    copy = tmp_path / "dump.liggghts"
    shutil.copy(dump, copy)
    assert known_dump_diameter(out, [str(copy)]) is None  # other path
    assert known_dump_diameter(tmp_path / "nothing", [str(dump)]) is None
    work = tmp_path / "out"
    shutil.copytree(out, work)
    st = os.stat(dump)
    os.utime(dump, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    try:
        assert known_dump_diameter(work, [str(dump)]) is None  # touched: read it again
    finally:
        os.utime(dump, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_wall_forces_are_cached_while_the_wall_dumps_are_unchanged(tmp_path, monkeypatch):
    from datafiles import D6_FLOW_TRAJ

    import collisio.observables as obs
    from collisio.readers import open_dump
    from collisio.workflows.parameters import resolve_run_parameters
    from collisio.workflows.run import WALLS_NAME, _wall_files, _wall_forces

    def same(a, b):
        assert list(a) == list(b) == ["step", "id", "z", "fx"]
        for c in a:
            assert a[c].dtype == b[c].dtype and np.array_equal(a[c], b[c]), c

    sidecar = resolve_run_parameters([str(D6_FLOW_TRAJ)]).sidecar
    cache = tmp_path / WALLS_NAME
    parsed = _wall_forces(sidecar)  # no cache: the wall dumps are parsed
    assert isinstance(parsed, dict) and parsed["step"].size > 0 and not cache.exists()
    # the columns of the public DataFrame table
    table = obs.wall_forces_from_frames(
        open_dump([str(f) for f in _wall_files(sidecar)]),
        first_step=(sidecar.get("stages") or {}).get("open_step"))
    same({c: table[c].to_numpy() for c in table.columns}, parsed)
    first = _wall_forces(sidecar, cache)
    assert cache.is_file()
    same(first, parsed)

    def _no_parse(*args, **kwargs):
        raise AssertionError("the wall dumps were parsed again")

    monkeypatch.setattr(obs, "wall_force_columns", _no_parse)
    same(_wall_forces(sidecar, cache), parsed)  # from the cache
    other = {**sidecar, "stages": {**(sidecar.get("stages") or {}), "open_step": 1}}
    with pytest.raises(AssertionError, match="parsed again"):
        _wall_forces(other, cache)  # another first step: the cache does not apply


def test_projection_of_the_used_columns_equals_that_of_whole_tables(analyzed):
    from collisio.observables import analyze_tables_plain
    from collisio.schema import TABLE_NAMES

    _, out, _ = analyzed
    kw = {"window": Window(), "outlet_width": 0.003, "outlet_center_x": 0.005, "base_z": 0.0,
          "density": 2500.0, "dt": 1e-5, "friction": 0.5}
    with EventStore.open(out / "events") as st:
        used = analyze_plain(st, **kw)
        whole = analyze_tables_plain(st.tables(*TABLE_NAMES), dict(st.attrs), **kw)
    assert list(used.data_vars) == list(whole.data_vars)
    assert float(used["collisions_in_window"].values) > 0
    for name in [*used.data_vars, *used.coords]:
        a, b = used[name], whole[name]
        assert a.dims == b.dims and a.attrs == b.attrs, name
        assert np.array_equal(a.values, b.values, equal_nan=a.values.dtype.kind == "f"), name
    assert {k: v for k, v in used.attrs.items() if k != "created"} == \
        {k: v for k, v in whole.attrs.items() if k != "created"}
