"""Re-projections of the committed campaign results for docs/phi_study.md (issue 16, part 1).

Reads only ``results/campaign/results/*.nc`` (the dumps and event stores were not kept) and
writes ``results/phi_study/reprojection.json``:

* the area rule: phi from the exact area of each disk inside the D x D window (the campaign's
  ``phi``) against whole disks counted by centre (``n_in_window * pi r^2 / D^2``), per case, and
  both refitted to Eq. 12 at each friction;
* V_c: gamma of ``V_c = sqrt(gamma g D)`` at each friction from the flux-weighted V_c of exits
  within d/2 of the centre (``v_c_m_per_s``), the volume-weighted V_c of the d x d cell
  (``v_c_cell_m_per_s``), and flux-weighted bands of 0.2 D .. 1.0 D rebuilt from the exit-speed
  profile (10 bins of 0.1 D across the outlet), each fitted over all 11 widths and over
  D >= 5 d.

and, for each run of the study kept with its dumps (``--variant NAME=CAMPAIGN_ROOT``, a root
made by ``collisio.workflows.campaign.run_case(..., keep_dumps=True)``, or a bare LIGGGHTS run
folder that was stopped during its discharge), ``results/phi_study/<NAME>.json``: phi of the record
(exact and centre rule) and of the sparse whole-silo frames from 0.5 s after the opening (both
rules; over the baseline's 0.5-3.2 s and over the whole discharge), with block-averaging errors.

Usage::

    .venv/bin/python scripts/phi_study.py [results/campaign] [results/phi_study] \
        [--variant NAME=ROOT ...]
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from collisio.fits.models import fit_eq12, fit_exit_velocity
from collisio.observables.blocking import block_average

PAPER = {"phi_a": {0.25: 0.758, 0.5: 0.725, 0.75: 0.714},
         "phi_c": {0.25: 2.74, 0.5: 2.14, 0.75: 2.32},
         "gamma": {0.25: 1.097, 0.5: 0.993, 0.75: 0.871}}


def _cases(root: Path) -> list[tuple[dict, xr.Dataset]]:
    out = []
    for nc in sorted((root / "results").glob("*.nc")):
        meta = json.loads(nc.with_suffix(".json").read_text())
        case = meta["case"]
        if case.get("kind", "paper") != "paper" or case["dt"] != 1e-5:
            continue
        out.append((case, xr.load_dataset(nc)))
    return out


def centre_rule_phi(ds: xr.Dataset) -> tuple[float, float]:
    """phi counting whole disks whose centre is in the window, flowing sampled frames."""
    win = json.loads(ds.attrs["window"])
    area = (win["xhi"] - win["xlo"]) * (win["zhi"] - win["zlo"])
    r = float(ds["diameter"]) / 2.0
    flowing = ds["sample_flowing"].values.astype(bool)
    series = ds["n_in_window"].values[flowing] * math.pi * r * r / area
    b = block_average(series)
    return b.mean, b.stderr


def exact_phi(ds: xr.Dataset) -> tuple[float, float]:
    """The campaign's phi, recomputed from its series (a check of the re-projection)."""
    flowing = ds["sample_flowing"].values.astype(bool)
    b = block_average(ds["phi_series"].values[flowing])
    return b.mean, b.stderr


def band_vc(ds: xr.Dataset, half_bins: int) -> tuple[float, float]:
    """Flux-weighted mean exit speed over the central 2*half_bins profile bins (0.1 D each).

    The error is the bins' spread propagated as independent: each bin's mean has the
    profile's standard error.
    """
    speed = ds["exit_speed_profile"].values
    err = ds["exit_speed_profile_stderr"].values
    count = ds["exit_count_profile"].values.astype(float)
    mid = speed.size // 2
    sl = slice(mid - half_bins, mid + half_bins)
    s, e, c = speed[sl], err[sl], count[sl]
    ok = np.isfinite(s) & (c > 0)
    if not ok.any():
        return math.nan, math.nan
    w = c[ok] / c[ok].sum()
    e_ok = np.where(np.isfinite(e[ok]), e[ok], 0.0)
    return float((w * s[ok]).sum()), float(np.sqrt((w * w * e_ok * e_ok).sum()))


def sparse_phi_series(run_dir: Path) -> dict:
    """phi in the D x D window of every sparse whole-silo frame of a run, both area rules.

    The window and the skip after the opening are the campaign's (``discharge_phi``).
    Works on a finished run and on one stopped during its discharge (no sidecar yet: the
    geometry then comes from the D = 10 d, mu = 0.5 paper case with the overrides in
    ``ROOT/params.json``, and the opening step from the screen's ``COLLISIO OPEN`` marker).
    """
    from collisio.observables import Window, resolve_geometry
    from collisio.observables.area import disk_rectangle_area
    from collisio.readers import open_dump
    from collisio.sidecar import load_sidecar
    from collisio.workflows.campaign import SPARSE_SKIP_S

    if (run_dir / "run.json").is_file():
        side = load_sidecar(run_dir)
        box = Window().resolve(resolve_geometry(side))
        dt = float(side["dt"])
        open_step = int(side["stages"]["open_step"])
        files = [str(run_dir / f) for f in side["dumps"]["sparse"]["files"]]
    else:  # stopped during the discharge: the deck's parameters and the OPEN marker
        from collisio.workflows.campaign import Case, case_params

        pfile = run_dir.parent.parent.parent / "params.json"
        over = json.loads(pfile.read_text()) if pfile.is_file() else {}
        prm = case_params(Case(10, 0.5, 1e-5), overrides=over)
        geo = {"outlet_width": prm.outlet_width, "outlet_center_x": prm.outlet_center_x,
               "base_z": prm.base_z, "silo_width": prm.silo_width, "depth": prm.depth}
        box = Window().resolve(resolve_geometry({"geometry": geo, "material": {
            "diameter": prm.diameter, "density": prm.density, "friction": prm.friction},
            "dt": prm.dt, "gravity": prm.gravity}))
        dt = prm.dt
        screen = (run_dir / "screen.txt").read_text().splitlines()
        open_step = int(next(ln.split()[2] for ln in screen if ln.startswith("COLLISIO OPEN")))
        files = [str(run_dir / "sparse.dump")]
    t, exact, centre, top = [], [], [], None
    for f in open_dump(files):
        if top is None:  # mean height of the 50 highest grains at the first frame, in d
            z = np.sort(f.positions[:, 2])[-50:]
            top = float((z.mean() - box.zlo) / (f.radius[0] * 2.0))
        if f.step < open_step + round(SPARSE_SKIP_S / dt):
            continue
        pos, r = f.positions, f.radius
        exact.append(float(disk_rectangle_area(pos[:, 0], pos[:, 2], r, box.xlo, box.xhi,
                                               box.zlo, box.zhi).sum()) / box.area)
        inside = ((pos[:, 0] >= box.xlo) & (pos[:, 0] < box.xhi) & (pos[:, 2] >= box.zlo)
                  & (pos[:, 2] < box.zhi))
        centre.append(float((np.pi * r[inside] ** 2).sum()) / box.area)
        t.append((f.step - open_step) * dt)
    return {"time_after_opening_s": t, "phi_exact": exact, "phi_centre": centre,
            "pile_top_d": top}


def cell_vc(run_dir: Path, every: int = 10) -> dict:
    """Volume-weighted V_c in cells of several heights at the outlet centre, from the record.

    Mean downward speed of the dumped grains whose centre lies in ``|x - xc| < w/2`` and
    ``z0 <= z < z1`` (every ``every``-th recorded frame): the campaign's cell
    (``[0, d)``), a cell centred on the outlet line (``[-d/2, d/2)``), one just below it
    (``[-d, 0)``) and a thin one on the line (``[-0.1 d, 0.1 d)``), each with ``w = d``.
    """
    from collisio.readers import open_dump
    from collisio.sidecar import load_sidecar

    side = load_sidecar(run_dir)
    g = side["geometry"]
    d = float(side["material"]["diameter"])
    xc, z0 = float(g["outlet_center_x"]), float(g["base_z"])
    cells = {"[0,d)": (0.0, 1.0), "[-d/2,d/2)": (-0.5, 0.5), "[-d,0)": (-1.0, 0.0),
             "[-0.1d,0.1d)": (-0.1, 0.1)}
    per = {k: [] for k in cells}
    files = [str(run_dir / f) for f in side["dumps"]["trajectory"]["files"]]
    for k, f in enumerate(open_dump(files)):
        if k % every:
            continue
        pos, vz = f.positions, f.velocities[:, 2]
        near = np.abs(pos[:, 0] - xc) < d / 2
        for name, (lo, hi) in cells.items():
            m = near & (pos[:, 2] >= z0 + lo * d) & (pos[:, 2] < z0 + hi * d)
            per[name].append(-vz[m])
    out = {}
    for name, chunks in per.items():
        frame_means = np.array([c.mean() for c in chunks if c.size])
        allv = np.concatenate(chunks) if chunks else np.empty(0)
        b = block_average(frame_means) if frame_means.size else None
        out[name] = {"v_c": float(allv.mean()) if allv.size else math.nan,
                     "n_samples": int(allv.size),
                     "stderr_block": b.stderr if b else math.nan}
    return out


def _stats(v: list[float]) -> dict:
    a = np.asarray(v, dtype=float)
    b = block_average(a)
    return {"n": int(a.size), "mean": b.mean, "stderr_block": b.stderr,
            "stderr_naive": b.naive_stderr}


def variant_summary(name: str, root: Path) -> dict:
    """phi of one study run: the record (if finished) and the sparse frames (both rules)."""
    runs = sorted(root.glob("work/*/run")) or [root]
    run_dir = runs[0]
    out: dict = {"variant": name, "run_dir": str(run_dir)}
    ncs = sorted((root / "results").glob("*.nc")) if (root / "results").is_dir() else []
    if ncs:
        ds = xr.load_dataset(ncs[0])
        meta = json.loads(ncs[0].with_suffix(".json").read_text())
        out["n_particles"] = meta.get("n_particles")
        out["cpu_seconds"] = (meta.get("simulation") or {}).get("cpu_seconds")
        if (run_dir / "run.json").is_file():
            from collisio.sidecar import load_sidecar

            out["parameters"] = load_sidecar(run_dir).get("parameters")
        ex, ex_e = exact_phi(ds)
        ce, ce_e = centre_rule_phi(ds)
        out["record"] = {"n_samples": int(ds["sample_flowing"].values.sum()),
                         "phi_exact": ex, "phi_exact_err": ex_e,
                         "phi_centre": ce, "phi_centre_err": ce_e,
                         "start_s_after_opening": None}
        out["summary"] = meta.get("summary")
        out["v_c_exit"] = float(ds["v_c_m_per_s"])
        out["v_c_cells"] = cell_vc(run_dir)
    series = sparse_phi_series(run_dir)
    out["pile_top_d_at_opening"] = series.pop("pile_top_d")
    t = np.asarray(series["time_after_opening_s"])
    base = t <= 3.2 + 1e-9  # the baseline's discharge: 0.5 s .. 3.2 s after the opening
    for rule in ("exact", "centre"):
        v = np.asarray(series[f"phi_{rule}"])
        out[f"sparse_{rule}_0.5-3.2s"] = _stats(list(v[base]))
        out[f"sparse_{rule}_all"] = _stats(list(v))
        if v.size > 3:
            coef, cov = np.polyfit(t, v, 1, cov=True)
            out[f"sparse_{rule}_trend_per_s"] = float(coef[0])
            out[f"sparse_{rule}_trend_per_s_err"] = float(np.sqrt(cov[0, 0]))
    out["sparse_series"] = series
    return out


def _fit_phi(d_mm: np.ndarray, phi: np.ndarray, err: np.ndarray) -> dict:
    sig = err if np.all(np.isfinite(err)) and np.all(err > 0) else None
    res = fit_eq12(d_mm, phi, sig)
    return {"a": res.params["a"], "a_err": res.stderr["a"], "b": res.params["b"],
            "c_mm": res.params["c"], "c_err": res.stderr["c"],
            "phi_10d": float(res.params["a"] * (1 + res.params["b"]
                                                * math.exp(-10.0 / res.params["c"])))}


def _fit_gamma(d_m: np.ndarray, vc: np.ndarray, err: np.ndarray) -> dict:
    ok = np.isfinite(vc)
    sig = err[ok] if np.all(np.isfinite(err[ok])) and np.all(err[ok] > 0) else None
    res = fit_exit_velocity(d_m[ok], vc[ok], sig)
    return {"gamma": res.params["gamma"], "gamma_err": res.stderr["gamma"],
            "weighted": sig is not None, "n": int(ok.sum())}


def main(root: Path, out: Path) -> dict:
    cases = _cases(root)
    per_case, by_mu = [], {}
    for case, ds in cases:
        d_d, mu = float(case["outlet_width_d"]), float(case["friction"])
        ex, ex_e = exact_phi(ds)
        ce, ce_e = centre_rule_phi(ds)
        row = {"D_d": d_d, "mu": mu, "phi_exact": ex, "phi_exact_err": ex_e,
               "phi_centre": ce, "phi_centre_err": ce_e, "phi_campaign": float(ds["phi"]),
               "discharge_phi": float(ds["discharge_phi"]),
               "v_c_exit": float(ds["v_c_m_per_s"]), "v_c_exit_err": float(
                   ds["v_c_m_per_s_stderr"]),
               "v_c_cell": float(ds["v_c_cell_m_per_s"]), "v_c_cell_err": float(
                   ds["v_c_cell_m_per_s_stderr"])}
        for k in (1, 2, 3, 4, 5):
            row[f"v_c_band_{2 * k / 10:g}D"], row[f"v_c_band_{2 * k / 10:g}D_err"] = band_vc(ds, k)
        per_case.append(row)
        by_mu.setdefault(mu, []).append(row)

    fits: dict[str, dict] = {}
    for mu, rows in sorted(by_mu.items()):
        rows.sort(key=lambda r: r["D_d"])
        d = np.array([r["D_d"] for r in rows])
        f = {"n_widths": len(rows), "paper": {k: v[mu] for k, v in PAPER.items()}}
        for rule in ("exact", "centre"):
            f[f"phi_{rule}"] = _fit_phi(d, np.array([r[f"phi_{rule}"] for r in rows]),
                                        np.array([r[f"phi_{rule}_err"] for r in rows]))
        f["discharge_phi"] = _fit_phi(d, np.array([r["discharge_phi"] for r in rows]),
                                      np.full(d.size, np.nan))
        names = ["v_c_exit", "v_c_cell"] + [f"v_c_band_{2 * k / 10:g}D" for k in (1, 2, 3, 4, 5)]
        for name in names:
            vc = np.array([r[name] for r in rows])
            err = np.array([r[f"{name}_err"] for r in rows])
            f[f"gamma_{name}"] = _fit_gamma(d * 1e-3, vc, err)
            big = d >= 5
            f[f"gamma_{name}_D>=5"] = _fit_gamma(d[big] * 1e-3, vc[big], err[big])
            f[f"gamma_{name}_unweighted"] = _fit_gamma(d * 1e-3, vc, np.full(d.size, np.nan))
        fits[f"{mu:g}"] = f
    result = {"source": str(root / "results"), "cases": per_case, "fits": fits}
    out.mkdir(parents=True, exist_ok=True)
    (out / "reprojection.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--variant")]
    variants = [a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--variant=")]
    dst = Path(args[1] if len(args) > 1 else "results/phi_study")
    for v in variants:
        vname, vroot = v.split("=", 1)
        summ = variant_summary(vname, Path(vroot))
        dst.mkdir(parents=True, exist_ok=True)
        (dst / f"{vname}.json").write_text(json.dumps(summ, indent=1, default=str) + "\n")
        print(vname, json.dumps({k: w for k, w in summ.items()
                                 if k not in ("sparse_series", "parameters", "summary")},
                                default=str, indent=1))
    res = main(Path(args[0] if args else "results/campaign"),
               Path(args[1] if len(args) > 1 else "results/phi_study"))
    for mu, f in res["fits"].items():
        print(f"mu = {mu}: paper a = {f['paper']['phi_a']}, gamma = {f['paper']['gamma']}")
        for rule in ("phi_exact", "phi_centre", "discharge_phi"):
            p = f[rule]
            print(f"  {rule:14s} a = {p['a']:.4f} +- {p['a_err']:.4f}  c = {p['c_mm']:.2f} mm  "
                  f"phi(10 d) = {p['phi_10d']:.4f}")
        for k, g in f.items():
            if k.startswith("gamma_"):
                print(f"  {k:34s} {g['gamma']:.4f} +- {g['gamma_err']:.4f} "
                      f"({'w' if g['weighted'] else 'unw'}, n={g['n']})")
