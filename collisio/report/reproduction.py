"""The campaign's write-up: combine the finished cases, fit Table I, draw Figs. 4-7.

:func:`write_reproduction` reads every ``ROOT/results/<case>.nc`` that the
campaign has finished, stacks them (:func:`collisio.observables.combine`),
writes ``ROOT/combined.nc`` and ``ROOT/table1.json`` (so ``collisio plot`` and
``collisio report`` work on ``ROOT``), saves the figures, and renders a
Markdown page with the cases done, Table I beside the paper's values, the
Γ ∝ D^α crossover and the time-lag tail exponents.  Every number on the page
is computed here from the datasets; nothing is typed in but the paper's values
(from :mod:`collisio.report.paper`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from collisio.atomic import write_text

__all__ = ["write_reproduction"]


def _fmt(value: float | None, err: float | None = None, digits: int = 3) -> str:
    from collisio.report.html import format_value

    if value is None or not np.isfinite(value):
        return "—"
    return format_value(float(value), None if err is None or not np.isfinite(err)
                        else float(err)) if err is not None else f"{value:.{digits}g}"


def _case_rows(paths: list[Path]) -> list[dict[str, Any]]:
    rows = []
    for p in paths:  # sorted by (mu, dt, D) below
        meta_path = p.with_suffix(".json")
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        s = meta.get("summary", {})
        case = meta.get("case", {})
        rows.append({"name": p.stem, "D": case.get("outlet_width_d"),
                     "mu": case.get("friction"), "dt": case.get("dt"),
                     "n_particles": meta.get("n_particles"),
                     "cpu_s": (meta.get("simulation") or {}).get("cpu_seconds"), **s,
                     "kind": case.get("kind", "paper")})
    return sorted(rows, key=lambda r: (r["mu"] or 0, -(r["dt"] or 0), r["D"] or 0))


def _alternative_rows(combined: Any, labels: dict[str, str], swap: dict[str, str],
                      fits: tuple[str, ...], column: str, intro: str) -> list[str]:
    """Table I rows of `fits` refitted with another definition of some variables.

    `swap` maps a variable of the fits (e.g. ``"phi"``) to the one that replaces
    it (e.g. ``"discharge_phi"``); their ``_stderr`` follow.  Nothing when the
    replacement is absent or all NaN (results of older versions).
    """
    from collisio.report.fitcurves import table1_rows

    if not all(v in combined and np.isfinite(combined[v]).any() for v in swap.values()):
        return []
    alt = combined.assign(**{k: combined[v] for k, v in swap.items()},
                          **{f"{k}_stderr": combined[f"{v}_stderr"] for k, v in swap.items()})
    rows = [r for r in table1_rows(alt) if r["key"].split(".")[0] in fits]
    out = ["", intro, "", f"| quantity | μ | collisio, {column} | paper | runs | χ²/dof |",
           "| --- | --- | --- | --- | --- | --- |"]
    return out + [_table1_line(r, labels) for r in rows]


def _sparse_phi_rows(combined: Any, labels: dict[str, str]) -> list[str]:
    """Eq. 12 for phi averaged the paper's way: sparse frames over the whole discharge."""
    return _alternative_rows(
        combined, labels, {"phi": "discharge_phi"}, ("phi_D",), "sparse frames",
        "φ averaged as the paper does, over frames 10,000 steps apart through the whole "
        "discharge (`discharge_phi`: the sparse dump from 0.5 s after the opening, about 27 "
        "frames), against the every-step record above:")


def _cell_vc_rows(combined: Any, labels: dict[str, str]) -> list[str]:
    """The V_c fits with the volume-weighted V_c (sampled particles at the outlet centre)."""
    if "v_c_cell_m_per_s" not in combined:
        return []
    ratio = np.asarray((combined["v_c_cell_m_per_s"] / combined["v_c_m_per_s"]).values)
    ratio = ratio[np.isfinite(ratio)]
    spread = (f"{np.median(ratio):.2f} of the other, {ratio.min():.2f}–{ratio.max():.2f} over "
              f"{ratio.size} runs" if ratio.size else "")
    return _alternative_rows(
        combined, labels, {"v_c_m_per_s": "v_c_cell_m_per_s"}, ("gamma_star_vc", "vc_D"),
        "volume-weighted V_c",
        "The paper does not say how it measures V_c at the outlet centre. Above, V_c is the "
        "mean downward speed of the *exits* within d/2 of the centre (flux-weighted: a "
        "faster grain crosses the base more often). Below, it is the mean downward speed of "
        "the particles *sampled* in the d × d cell on the base at the centre "
        f"(`v_c_cell_m_per_s`, volume-weighted: {spread}), refitted:")


def _table1_line(r: dict[str, Any], labels: dict[str, str]) -> str:
    """One Markdown row of a Table I fit (a row of :func:`table1_rows`)."""
    if r["value"] is None:
        ours = f"— ({r['reason']})"
    elif r["stderr"] is None or not abs(r["stderr"]) < abs(r["value"]):
        ours = f"ill-determined ({r['value']:.3g} ± {r['stderr']:.2g})"
    else:
        ours = _fmt(r["value"], r["stderr"])
    paper = "—" if r["paper"] is None else f"{r['paper']:g}"
    chi2 = "—" if r["chi2_dof"] is None else f"{r['chi2_dof']:.3g}"
    return (f"| {labels[r['key']]} | {r['friction']:g} | {ours} | {paper} "
            f"| {r['n'] or '—'} | {chi2} |")


def _avalanche_section(cases: list[tuple[dict[str, Any], Any]]) -> list[str]:
    """The page's avalanche table, growth fits and answer to the paper's question."""
    from collisio.report.avalanches import avalanche_rows, fit_growth, growth_points, verdict

    rows = avalanche_rows(cases)
    lines = ["", "## Avalanches and the critical outlet size", "",
             "An avalanche is the discharge between two consecutive clog detections (arch "
             "grains included; `collisio.observables.discharge`). Sizes are exact, from the "
             "deck's exit counter, where the case has one (an arch removal after which only "
             "the arch grains leave did not restart the flow: a *failed removal*, not an "
             "avalanche). Cases run before the counter existed get exact sizes from a case "
             "with the counter that repeats their trajectory (serial LIGGGHTS runs of the same "
             "deck and seed are identical step for step, and the counter does not perturb "
             "them: an avalanche case's first 3 s are its paper case) — marked †. Otherwise "
             "only durations are known, and the size is estimated as the record's flow rate "
             "times the mean duration (*est.*). Means are over complete avalanches; ± is one "
             "standard error.", "",
             "| case | discharge (s) | clogs | complete | failed removals | ⟨T⟩ (s) "
             "| ⟨s⟩ exact | ⟨s⟩ est. | exact / est. |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    ratios = []
    for r in rows:
        if not r.n_clogs:
            continue
        ratio = r.mean_size / r.estimated_size if r.has_exact and r.estimated_size else None
        if ratio is not None and np.isfinite(ratio) and r.n_complete >= 2:
            ratios.append(ratio)
        lines.append(f"| {r.case} | {r.discharge_time:.3g} | {r.n_clogs} | {r.n_complete} "
                     f"| {r.n_failed_removals if r.has_exact else '—'} "
                     f"| {_fmt(r.mean_duration, r.mean_duration_stderr)} "
                     f"| {_fmt(r.mean_size, r.mean_size_stderr)}"
                     f"{' †' if r.exact_source.startswith('same') else ''} "
                     f"| {_fmt(r.estimated_size, r.estimated_size_stderr)} "
                     f"| {_fmt(ratio)} |")
    no_clog = sorted({(r.friction, r.outlet_width_d) for r in rows if not r.n_clogs})
    if no_clog:
        by_mu: dict[float, list[float]] = {}
        for mu, d in no_clog:
            by_mu.setdefault(mu, []).append(d)
        lines += ["", "No clog in the whole discharge: " + "; ".join(
            f"μ = {mu:g} at D = {', '.join(f'{d:g}' for d in ds)} d"
            for mu, ds in sorted(by_mu.items())) + "."]
    if ratios:
        lines += ["", f"Estimator check on the {len(ratios)} case(s) with an exact size and "
                  f"≥ 2 avalanches: exact / estimated = {min(ratios):.2f}–{max(ratios):.2f} "
                  f"(mean {np.mean(ratios):.2f}). The estimate is not reliable: the record's "
                  "0.2 s flow rate is not the avalanches' mean rate, and the durations count as "
                  "flow the time the arrested packing (and the last re-introduced grains, "
                  "falling onto the pile) takes to fall below the Ek threshold. Only exact sizes "
                  "enter the fits."]
    lines += ["", "Growth of ⟨s⟩ with D (points: the longest discharge at each D with ≥ 2 "
              "complete avalanches of exact size). Fitted in log space: critical "
              "⟨s⟩ = A (D_c − D)^−γ "
              "(Janda et al. 2008) against A e^{D/ℓ} and A e^{cD²} (no divergence; the "
              "second is the inverse of the clogging-configuration fraction of Thomas & "
              "Durian 2015). Rule: a divergence is claimed only if the critical law is best "
              "by AIC by more than 2 over each other and puts D_c within 1.5 × the largest "
              "D, with a standard error below D_c − D_max.", ""]
    for mu in sorted({r.friction for r in rows}):
        pts = growth_points(rows, mu)
        cmp_ = fit_growth(pts)
        used = ", ".join(f"{p[0].outlet_width_d:g}" for p in pts)
        if isinstance(cmp_, str):
            lines.append(f"- μ = {mu:g}: no fit ({cmp_}; D = {used or 'none'})")
            continue
        aic = ", ".join(f"{k} {v:.2g}" for k, v in sorted(cmp_.delta_aic.items()))
        d_max = max(p[0].outlet_width_d for p in pts)
        lines.append(f"- μ = {mu:g} (D = {used} d): best {cmp_.best}; ΔAIC {aic}. "
                     f"Verdict: {verdict(cmp_, d_max)}.")
    lines += _censored_growth_lines(rows)
    return lines


def _censored_growth_lines(rows: list[Any]) -> list[str]:
    """The growth laws fitted to every avalanche, the running ones included."""
    from collisio.report.avalanches import fit_growth_censored, likelihood_data, verdict

    mus = sorted({r.friction for r in rows})
    data = {mu: likelihood_data(rows, mu) for mu in mus}
    cv = [(r, np.std(r.sizes, ddof=1) / np.mean(r.sizes)) for mu in mus for r in data[mu][3]
          if len(r.sizes) >= 8]
    check = (" An exponential has a coefficient of variation of 1; the cases with at least 8 "
             "avalanches give " + ", ".join(f"{v:.2f} (μ = {r.friction:g}, D = "
                                            f"{r.outlet_width_d:g} d)" for r, v in cv) + "."
             if cv else "")
    lines = ["", "The discharges that did not clog hold information the means cannot use: "
             "an avalanche still running when the run ends is larger than the grains that "
             "left. Fitted by maximum likelihood to every avalanche of exact size, complete or "
             "still running (`collisio.fits.fit_avalanche_growth_censored`: sizes "
             "exponentially distributed about ⟨s⟩(D), the law of Janda et al. 2008; at each D "
             f"the longest discharge with the exit counter).{check} Same laws and rule:", ""]
    for mu in mus:
        x, _, complete, used = data[mu]
        cmp_ = fit_growth_censored(data[mu])
        where = ", ".join(f"{r.outlet_width_d:g}" for r in used) or "none"
        if isinstance(cmp_, str):
            lines.append(f"- μ = {mu:g}: no fit ({cmp_}; D = {where})")
            continue
        aic = ", ".join(f"{k} {v:.2g}" for k, v in sorted(cmp_.delta_aic.items()))
        lines.append(f"- μ = {mu:g} ({int(complete.sum())} complete and "
                     f"{int((~complete).sum())} running avalanches, D = {where} d): best "
                     f"{cmp_.best}; ΔAIC {aic}. Verdict: "
                     f"{verdict(cmp_, float(x[complete].max()))}.")
    return lines


def _tail_exponents(paths: list[Path]) -> list[tuple[str, float, float, int]]:
    """(case, alpha, stderr, n_tail) of the window-wide time-lag tail of each case."""
    import xarray as xr

    from collisio.errors import CollisioError
    from collisio.fits import fit_powerlaw_tail

    out = []
    for p in paths:
        with xr.open_dataset(p) as ds:
            if "time_lags_window" not in ds:
                continue
            lags = np.asarray(ds["time_lags_window"].values, dtype=float)
        try:
            fit = fit_powerlaw_tail(lags)
        except CollisioError:
            continue
        out.append((p.stem, float(fit.params["alpha"]), float(fit.stderr["alpha"]),
                    int(fit.extra.get("n_tail", 0))))
    return out


def write_reproduction(root: str | os.PathLike[str], doc: str | os.PathLike[str],
                       figures: str | os.PathLike[str], *, planned: list[str] | None = None
                       ) -> Path:
    """Write the reproduction page from the campaign's finished cases.

    Parameters
    ----------
    root : path-like
        Campaign folder (``results/<case>.nc``).
    doc : path-like
        Markdown file to write (e.g. ``docs/reproduction.md``).
    figures : path-like
        Folder for the PNG figures (linked relative to ``doc``).
    planned : list of str, optional
        Names of every case of the grid, to list what is still to run.

    Returns
    -------
    Path
        The page written.
    """
    import xarray as xr

    from collisio.observables import combine
    from collisio.report.combined import write_combined
    from collisio.report.fitcurves import crossover_fits, plot_fits
    from collisio.report.paper import TABLE_I
    from collisio.report.plots import save_figures

    root, doc, figures = Path(root), Path(doc), Path(figures)
    paths = sorted((root / "results").glob("*.nc"))
    if not paths:
        from collisio.errors import ParameterError

        raise ParameterError(f"{root / 'results'}: no finished case yet; run the campaign first")
    loaded = [xr.load_dataset(p) for p in paths]
    cases = _case_rows(paths)  # sorted by (mu, dt, D)
    by_name = {c["name"]: c for c in cases}
    metas = [{"name": p.stem, "kind": by_name[p.stem]["kind"],
              "friction": by_name[p.stem]["mu"], "outlet_width_d": by_name[p.stem]["D"]}
             for p in paths]
    # Table I and the figures use the paper's protocol only; the long avalanche
    # discharges repeat a paper case's D and mu and would count it twice.
    datasets = [ds for ds, m in zip(loaded, metas, strict=True) if m["kind"] == "paper"]
    if not datasets:
        from collisio.errors import ParameterError

        raise ParameterError(f"{root / 'results'}: no finished case of the paper's grid yet")
    combined = combine(datasets)
    rows = write_combined(combined, root)
    figs = save_figures(combined, figures, formats=("png",), dpi=110, fits=plot_fits(combined))
    cross = crossover_fits(combined)
    tails = _tail_exponents([root / "results" / f"{c['name']}.nc" for c in cases
                             if c["kind"] == "paper"])  # avalanche cases record 0.02 s

    rel = os.path.relpath(figures, doc.parent)
    lines = [
        "# Reproducing Arévalo, PRE 105, 044901 (2022) with collisio",
        "",
        "Generated by `collisio campaign --write-up` from the finished cases in "
        f"`{root}/results/` (one netCDF dataset of observables per case; the dumps are not "
        "kept). Every number below is computed from those datasets.",
        "",
        f"## Cases finished: {len(paths)}" + (
            f" ({sum(p.stem in planned for p in paths)} of the {len(planned)} planned)"
            if planned and any(p.stem not in planned for p in paths)
            else f" of {len(planned)}" if planned else ""),
        "",
        "| case | N | Γ (s⁻¹) | φ | Γ* (s⁻¹ mm⁻²) | V_c (m/s) | T (m²/s²) | T_L* (s mm²) | clogs "
        "| flowing time (s) | LIGGGHTS CPU (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in cases:
        lines.append(
            f"| {c['name']} | {c.get('n_particles') or '—'} "
            f"| {_fmt(c.get('gamma_per_s'), c.get('gamma_per_s_stderr'))} "
            f"| {_fmt(c.get('phi'), c.get('phi_stderr'))} "
            f"| {_fmt(c.get('gamma_star_per_s_mm2'), c.get('gamma_star_per_s_mm2_stderr'))} "
            f"| {_fmt(c.get('v_c_m_per_s'), c.get('v_c_m_per_s_stderr'))} "
            f"| {_fmt(c.get('granular_temperature'), c.get('granular_temperature_stderr'))} "
            f"| {_fmt(c.get('t_l_star'), c.get('t_l_star_stderr'))} "
            f"| {c.get('n_clogs', '—')} | {_fmt(c.get('flowing_time_s'))} "
            f"| {_fmt(c.get('cpu_s'))} |")
    if planned:
        todo = [n for n in planned if n not in {p.stem for p in paths}]
        if todo:
            lines += ["", f"Still to run ({len(todo)}): " + ", ".join(f"`{n}`" for n in todo)
                      + ". Run `collisio campaign` again to continue; finished cases are "
                      "skipped."]
    lines += ["", "## Table I", "",
              "Eq. 12 fits, φ(D) = a(1 + b e^{−D/c}) and the same form for Γ*(D) and Γ*(V_c), "
              "and V_c = √(γ g D), at dt = 1e-5 s, D in mm; ± is one standard error of the fit. "
              "A row without a value had too few finished outlet widths for that μ; a fit "
              "whose standard error exceeds its value is shown as ill-determined. χ²/dof is "
              "given for fits weighted by the runs' standard errors; — marks an unweighted fit "
              "(some run of that μ has no standard error for the quantity).", "",
              "| quantity | μ | collisio | paper | runs | χ²/dof |",
              "| --- | --- | --- | --- | --- | --- |"]
    labels = {r.key: r.label + (f" ({r.units})" if r.units != "1" else "") for r in TABLE_I}
    lines += [_table1_line(r, labels) for r in rows]
    lines += _sparse_phi_rows(combined, labels)
    lines += _cell_vc_rows(combined, labels)
    lines.append("")
    lines += ["## Γ ∝ D^α", ""]
    for (_, mu), fit in sorted(cross.items()):
        if isinstance(fit, str):
            lines.append(f"- μ = {mu:g}: no fit ({fit})")
        elif not all(abs(fit.stderr[k]) < abs(fit.params[k]) for k in ("alpha1", "alpha2",
                                                                       "x_cross")):
            lines.append(f"- μ = {mu:g}: ill-determined with {fit.n} outlet widths "
                         f"(α₂ = {fit.params['alpha2']:.3g} ± {fit.stderr['alpha2']:.2g}); the "
                         "crossover needs widths on both sides of it")
        else:
            p, e = fit.params, fit.stderr
            lines.append(f"- μ = {mu:g}: α₁ = {_fmt(p['alpha1'], e['alpha1'])} below "
                         f"D× = {_fmt(p['x_cross'], e['x_cross'])} mm, α₂ = "
                         f"{_fmt(p['alpha2'], e['alpha2'])} above (paper: 3 and 2, crossover "
                         "≈ 7 d)")
    lines += _avalanche_section(list(zip(metas, loaded, strict=True)))
    lines += ["", "## Time-lag tail exponents (window-wide lags, maximum likelihood)", "",
              "| case | α | tail points |", "| --- | --- | --- |"]
    lines += [f"| {n} | {_fmt(a, e)} | {k} |" for n, a, e, k in tails]
    lines += ["", "Paper: the PDF falls roughly as ΔT⁻² (a guide to the eye over the middle "
              "decades of Fig. 7a). The maximum-likelihood fit (Clauset-style choice of the "
              "tail's start x_min) instead takes the part of the PDF that is best described by "
              "a power law; for large D that is the far tail, where many collisions per second "
              "make long lags exponentially rare, so α grows with D. Fig. 7 below shows the "
              "slope −2 guide beside the PDFs.", "", "## Figures", ""]
    for f in figs:
        lines.append(f"![{f.stem}]({rel}/{f.name})")
    lines += ["", "## Differences from the paper", "",
              "- **Run length.** Each case records 20,000 consecutive steps (0.2 s) after "
              "300,000 steps of discharge, as the paper does for the collision counts; the "
              "paper's averages use about 1000 frames 10,000 steps apart (100 s of flow), which "
              "would cost about 2 h of LIGGGHTS per case here. collisio's averages (φ, V_c, T) "
              "come from the same 0.2 s, so their errors are larger than the paper's; φ is "
              "also averaged the paper's way over the sparse frames of the whole discharge "
              "(about 27 frames 10,000 steps apart), and Table I gives both fits.",
              "- **Clog criterion.** The deck uses the translational kinetic energy "
              "(< 1e-10 J): rattlers spinning against the front and back walls keep about "
              "4e-10 J of rotational energy for seconds, so the total never falls below the "
              "threshold. The paper does not say which it used.",
              "- **Arch removal.** The grains over the outlet within 1 d of the lowest one are "
              "mirrored below the base; a removal that does not restart the flow is followed "
              "by another (the avalanche table counts them as failed removals where sizes are "
              "exact).",
              "- **V_c.** The paper does not say how V_c is measured at the outlet centre. "
              "collisio gives the mean over exit events (flux-weighted) and over the particles "
              "sampled at the centre (volume-weighted); γ ∝ V_c², so the choice alone moves γ "
              "by twice their ratio's distance from 1. Table I gives γ both ways.",
              "- **Tall silos.** H = 200 d from D = 10 d (the paper does not say where its "
              "200 d starts) and 220 d at D = 15 d.",
              "- **Avalanches.** The paper does not measure avalanches; it answers the "
              "question of a critical outlet size from the smoothness of Γ* and of the "
              "velocity PDFs. The avalanche section above adds the direct test of Janda et "
              "al. (2008) on collisio's own discharges, which are short (3 s, and 10 s for "
              "the avalanche cases) next to experiments (hours), so the largest outlets that "
              "clog contribute few avalanches.",
              "- **φ and γ.** Why φ lies above the paper's, and which V_c definition the "
              "paper's γ supports, is studied variant by variant (fill, averaging length, area "
              "rule, V_c band and weighting) in [phi_study.md](phi_study.md).",
              ""]
    doc.parent.mkdir(parents=True, exist_ok=True)
    write_text(doc, "\n".join(lines))
    return doc
