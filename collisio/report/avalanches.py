"""Avalanche statistics across a campaign: is there a critical outlet size?

Each finished case holds the avalanches of its whole discharge
(``discharge_*`` variables, :mod:`collisio.observables.discharge`).  This
module turns them into one row per case and fits the growth of the mean
avalanche size with the outlet width, by friction
(:func:`collisio.fits.fit_avalanche_growth`: a critical divergence
``A (D_c - D)^-gamma`` against growth without one).

Sizes are exact (the deck's exit counter) when the case has it, or when a case
with the counter repeats its trajectory.  Cases from decks older than the
counter otherwise have only durations; for them the size is *estimated* as
``Q <T>``, the record's flow rate times the mean duration, and the rows say
so.  Where both exist, :func:`avalanche_rows` gives both, so the estimator is
checked on the same runs; only exact sizes enter the growth fits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["AvalancheRow", "avalanche_rows", "growth_points", "fit_growth", "verdict",
           "likelihood_data", "fit_growth_censored"]


@dataclass(frozen=True)
class AvalancheRow:
    """Avalanches of one case's discharge.

    Attributes
    ----------
    case, kind : str
        Case name and kind (``paper`` or ``avalanche``).
    friction, outlet_width_d : float
        mu and D/d.
    discharge_time : float
        Opening to end, s.
    n_clogs, n_complete, n_failed_removals : int
        Clogs detected; complete avalanches (between two clogs); arch removals
        that did not restart the flow (only the arch grains left before the next
        detection), which are not counted as avalanches.
    mean_duration, mean_duration_stderr : float
        Of the complete avalanches, s (NaN without any).
    mean_size, mean_size_stderr : float
        Exact mean size (grains, arch grains included); NaN without a counter.
    estimated_size, estimated_size_stderr : float
        ``Q <T>`` with the record's flow rate Q (grains/s), grains.
    exact_source : str
        Where the exact sizes come from: ``"counter"`` (the case's own),
        ``"same trajectory in <case>"`` (see :func:`avalanche_rows`), or ``""``.
    sizes : tuple of float
        The exact sizes of the complete avalanches (grains; empty without).
    running_size : float
        Grains that left after the last clog (or, without a clog, after the
        opening) until the end of the run: an avalanche still running, a lower
        bound of its size.  NaN without the case's own counter.
    """

    case: str
    kind: str
    friction: float
    outlet_width_d: float
    discharge_time: float
    n_clogs: int
    n_complete: int
    n_failed_removals: int
    mean_duration: float
    mean_duration_stderr: float
    mean_size: float
    mean_size_stderr: float
    estimated_size: float
    estimated_size_stderr: float
    exact_source: str = ""
    sizes: tuple[float, ...] = ()
    running_size: float = math.nan

    @property
    def has_exact(self) -> bool:
        return bool(np.isfinite(self.mean_size))


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    se = float(np.std(x, ddof=1) / np.sqrt(x.size)) if x.size > 1 else math.nan
    return float(np.mean(x)), se


def avalanche_rows(cases: Iterable[tuple[dict[str, Any], Any]]) -> list[AvalancheRow]:
    """One row per case that holds discharge avalanches.

    Parameters
    ----------
    cases : iterable of (dict, xarray.Dataset)
        The case record (``{"name", "kind", "friction", "outlet_width_d"}``)
        and its result dataset.

    Returns
    -------
    list of AvalancheRow
        Sorted by (friction, D, kind).
    """
    raw = []
    for meta, ds in cases:
        if "discharge_avalanche_duration" not in ds:
            continue
        size = np.asarray(ds["discharge_avalanche_size"].values, dtype=float)
        raw.append((meta, ds, {
            "dur": np.asarray(ds["discharge_avalanche_duration"].values, dtype=float),
            "size": size,
            "arch": (np.asarray(ds["discharge_avalanche_arch_size"].values, dtype=float)
                     if "discharge_avalanche_arch_size" in ds else np.zeros_like(size)),
            "start": (np.asarray(ds["discharge_avalanche_start_step"].values, dtype=np.int64)
                      if "discharge_avalanche_start_step" in ds
                      else np.full(size.shape, -1, dtype=np.int64))}))
    rows = []
    for meta, ds, a in raw:
        size, source = a["size"], "counter" if np.isfinite(a["size"]).all() else ""
        if size.size and not source:
            size, source = _twin_sizes(meta, a, raw)
        # A removal that did not restart the flow lets out its arch grains only: not an
        # avalanche (known only with exact sizes; NaN sizes are kept).
        failed = np.isfinite(size) & (size <= a["arch"])
        dur, size = a["dur"][~failed], size[~failed]
        t, t_se = _mean_se(dur)
        s, s_se = _mean_se(size)
        q = float(ds["flow_rate_per_s"]) if "flow_rate_per_s" in ds else math.nan
        q_se = float(ds["flow_rate_per_s_stderr"]) if "flow_rate_per_s_stderr" in ds else 0.0
        running = math.nan
        if source == "counter" and "discharge_n_exited" in ds:
            total = float(ds["discharge_n_exited"])
            first = float(ds["discharge_initial_size"])
            # after the last detection; without any, the whole discharge (= first)
            running = (total - first - float(a["size"].sum())
                       if int(ds["discharge_n_clogs"]) else total)
        est = q * t
        est_se = (abs(est) * math.hypot(t_se / t if t else math.nan, q_se / q if q else 0.0)
                  if np.isfinite(est) else math.nan)
        rows.append(AvalancheRow(
            case=meta["name"], kind=meta.get("kind") or "paper",
            friction=float(meta["friction"]), outlet_width_d=float(meta["outlet_width_d"]),
            discharge_time=float(ds["discharge_time"]), n_clogs=int(ds["discharge_n_clogs"]),
            n_complete=int(dur.size), n_failed_removals=int(failed.sum()),
            mean_duration=t, mean_duration_stderr=t_se,
            mean_size=s, mean_size_stderr=s_se, estimated_size=est,
            estimated_size_stderr=est_se, exact_source=source,
            sizes=tuple(float(v) for v in size) if np.isfinite(size).all() else (),
            running_size=running))
    return sorted(rows, key=lambda r: (r.friction, r.outlet_width_d, r.kind))


def _twin_sizes(meta: dict[str, Any], a: dict[str, np.ndarray],
                raw: list[tuple[dict[str, Any], Any, dict[str, np.ndarray]]]
                ) -> tuple[np.ndarray, str]:
    """Exact sizes of a counter-less case from a case with a counter on the same trajectory.

    Serial LIGGGHTS runs of the same deck, seed and parameters repeat bit for bit,
    and the exit counter does not perturb them, so an avalanche case shares its
    first 3 s with the paper case at the same D and mu: the avalanches that start
    at the same steps are the same avalanches.  Used only when every avalanche
    of the case is found, with the same duration, in the other.
    """
    for other, _, b in raw:
        if (other["name"] == meta["name"] or other["friction"] != meta["friction"]
                or other["outlet_width_d"] != meta["outlet_width_d"]
                or not np.isfinite(b["size"]).all() or (a["start"] < 0).any()):
            continue
        k = np.searchsorted(b["start"], a["start"])
        k = np.minimum(k, max(b["start"].size - 1, 0))
        if (b["start"].size and np.array_equal(b["start"][k], a["start"])
                and np.allclose(b["dur"][k], a["dur"], rtol=0, atol=1e-9)):
            return b["size"][k].astype(float), f"same trajectory in {other['name']}"
    return a["size"], ""


def _longest_per_width(rows: list[AvalancheRow], friction: float,
                       keep: Callable[[AvalancheRow], bool]) -> dict[float, AvalancheRow]:
    """At each D of one friction, the kept case with the longest discharge (the first
    one listed on a tie): cases at one D are never pooled."""
    best: dict[float, AvalancheRow] = {}
    for r in rows:
        if r.friction != friction or not keep(r):
            continue
        cur = best.get(r.outlet_width_d)
        if cur is None or r.discharge_time > cur.discharge_time:
            best[r.outlet_width_d] = r
    return best


def growth_points(rows: list[AvalancheRow], friction: float, *, min_avalanches: int = 2
                  ) -> list[tuple[AvalancheRow, float, float, bool]]:
    """The mean size at each D of one friction, from the best case there.

    The best case is the one with the longest discharge (an avalanche case over
    the paper case at the same D: their first 3 s are the same run, so they are
    never pooled).  Only exact means are used: the estimate ``Q <T>`` counts the
    time the arrested packing takes to fall below the Ek threshold as flow, and
    is biased high (the page measures by how much).

    Parameters
    ----------
    rows : list of AvalancheRow
    friction : float
    min_avalanches : int
        Complete avalanches needed for a point.

    Returns
    -------
    list of (row, mean size, stderr, exact)
    """
    best = _longest_per_width(rows, friction, lambda r: True)
    out = []
    for d in sorted(best):
        r = best[d]
        if r.n_complete < min_avalanches:
            continue
        if r.has_exact:
            out.append((r, r.mean_size, r.mean_size_stderr, True))
    return out


def fit_growth(points: list[tuple[AvalancheRow, float, float, bool]]) -> Any:
    """:func:`collisio.fits.fit_avalanche_growth` of growth points, or a reason string."""
    from collisio.errors import CollisioError
    from collisio.fits.avalanche import fit_avalanche_growth

    if len(points) < 4:
        return (f"{len(points)} outlet width(s) with at least 2 complete avalanches of exact "
                "size; 4 needed")
    d = np.array([p[0].outlet_width_d for p in points])
    s = np.array([p[1] for p in points])
    e = np.array([p[2] for p in points])
    sigma = e if np.all(np.isfinite(e) & (e > 0)) else None
    try:
        return fit_avalanche_growth(d, s, sigma)
    except CollisioError as exc:
        return str(exc)


def verdict(comparison: Any, d_max: float) -> str:
    """One sentence on whether the fits single out a critical outlet size.

    Rule (stated on the page): the data point to a divergence only if the
    critical law is the best by AIC, better than every other by more than 2,
    and puts D_c within 1.5 times the largest clogging D with a standard
    error below D_c - d_max.
    """
    crit = comparison.fits.get("critical")
    if crit is None:
        return "no evidence of a critical outlet size: the critical law did not converge"
    xc, xc_se = crit.params["x_c"], crit.stderr["x_c"]
    others = [v for k, v in comparison.delta_aic.items() if k != "critical"]
    wins = comparison.best == "critical" and all(v > 2 for v in others)
    near = xc < 1.5 * d_max and np.isfinite(xc_se) and xc_se < xc - d_max
    where = f"D_c = {xc:.3g} ± {xc_se:.2g} d"
    if wins and near:
        return f"the data favour a divergence at {where}"
    if wins:
        why = f"its {where} is not pinned down near the data"
    elif comparison.best == "critical":
        rival = min(others)
        name = next(k for k, v in comparison.delta_aic.items() if k != "critical" and v == rival)
        why = f"it fits best, but the {name} law is within ΔAIC = {rival:.2g} (< 2) of it"
    else:
        why = "another law fits as well or better by AIC"
    return (f"no evidence of a critical outlet size: {why} (critical fit: {where}, "
            f"ΔAIC = {comparison.delta_aic['critical']:.2g})")


def likelihood_data(rows: list[AvalancheRow], friction: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[AvalancheRow]]:
    """Every exactly known avalanche of one friction, complete or still running.

    At each D the case with the longest discharge among those with exact sizes
    is used (cases at one D are never pooled: an avalanche case repeats the
    paper case's trajectory).  A case contributes its complete avalanches and
    the one still running at the end of the run (:attr:`AvalancheRow.running_size`,
    when > 0); a case without a clog contributes its whole discharge as a running
    avalanche.  The stretch from the opening to the first clog is left out, as in
    the means (it starts from a settled packing).

    Returns
    -------
    outlet_width_d, size, complete : ndarray, shape (n,)
        D/d, grains, and True for a complete avalanche.
    used : list of AvalancheRow
        The cases used, by D.
    """
    best = _longest_per_width(
        rows, friction, lambda r: r.exact_source == "counter" and np.isfinite(r.running_size))
    x: list[float] = []
    size: list[float] = []
    complete: list[bool] = []
    used = [best[d] for d in sorted(best)]
    for r in used:
        x += [r.outlet_width_d] * len(r.sizes)
        size += list(r.sizes)
        complete += [True] * len(r.sizes)
        if r.running_size > 0:
            x.append(r.outlet_width_d)
            size.append(r.running_size)
            complete.append(False)
    return (np.array(x, dtype=np.float64), np.array(size, dtype=np.float64),
            np.array(complete, dtype=bool), used)


def fit_growth_censored(data: tuple[np.ndarray, np.ndarray, np.ndarray, list[AvalancheRow]]
                        ) -> Any:
    """:func:`collisio.fits.fit_avalanche_growth_censored` of :func:`likelihood_data`,
    or a reason string."""
    from collisio.errors import CollisioError
    from collisio.fits import fit_avalanche_growth_censored

    x, size, complete, _ = data
    try:
        return fit_avalanche_growth_censored(x, size, complete)
    except CollisioError as exc:
        return str(exc)
