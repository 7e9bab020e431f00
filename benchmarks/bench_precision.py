"""The ``%g`` corrections against full precision, on real every-step LIGGGHTS dumps.

For each run folder (``collisio simulate`` output: ``traj.dump.gz`` printed at
``%.15g``, every step, and ``run.json``), the trajectory is re-printed with
LIGGGHTS's default ``%g`` (6 significant digits) through
``collisio.readers.write_dump`` and the collisions are extracted four ways:
full precision (the reference), raw ``%g`` (no correction), the hysteresis on
the printed rounding bound, and the kinematic correction (the default,
``correction="auto"``).  Printed per run:

* the collision counts and their deviation from full precision;
* the fraction of the full-precision begins with a begin of the same pair
  within 0 and within 1 step (and the same for the ends);
* the cost of each correction: the CPU time of ``EventExtractor.process`` over
  the ``%g`` frames (parsed beforehand, in memory) against the full-precision
  path on the same frames (``correction="none"``), best of ``--repeat``; and
  "end to end": ``extract()`` of the ``%g`` text with the kinematic correction
  (parse, events, store) against ``extract()`` of the same frames printed at
  ``%.15g`` (both plain text), as a user with either dump would see it.

The bundled fixtures are the runs the correction was designed on ("tuning");
other folders given with ``--runs`` are reported as held out.

A last row times the corrections on large frames, the synthetic slab of
``make_dumps.py`` (10,000 grains, frames one step apart, re-printed at ``%g``;
its motion is not a real integration, so the carried intervals often restart,
but the work per frame is the same).

Usage::

    python benchmarks/bench_precision.py [--runs DIR ...] [--repeat 3] [--no-fixtures]
                                         [--large 10000 30]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = [ROOT / "fixtures" / "silo_D3_clog", ROOT / "fixtures" / "silo_D6_flow"]


def _within(ref, other, steps: int) -> float:
    """Fraction of ``ref`` events with an event of the same pair in ``other`` within steps."""
    if len(ref) == 0:
        return float("nan")
    by_pair: dict[tuple[int, int], list[int]] = {}
    for i, j, s in zip(other["i"], other["j"], other["step"], strict=True):
        by_pair.setdefault((int(i), int(j)), []).append(int(s))
    hit = 0
    for i, j, s in zip(ref["i"], ref["j"], ref["step"], strict=True):
        if any(abs(t - int(s)) <= steps for t in by_pair.get((int(i), int(j)), [])):
            hit += 1
    return hit / len(ref)


def _events(frames, store: Path, sidecar, correction: str):
    from collisio.store import EventStore
    from collisio.workflows.extraction import extract

    shutil.rmtree(store, ignore_errors=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        extract(frames, store, sidecar=sidecar, sample_every=0, correction=correction)
    st = EventStore.open(store)
    return st.table("contact_begin"), st.table("contact_end")


CORRECTIONS = ("none", "hysteresis", "kinematic")


def _time_process(frames: list, dt: float, base_z: float, density: float, repeat: int,
                  n_particles: int | None = None) -> dict[str, float]:
    """Best CPU time of EventExtractor.process over in-memory frames per correction, s.

    CPU time of this (single-threaded) process, not wall time: the machine is
    shared, and waiting for a core is not the correction's cost.  The
    corrections are timed in turn within each repeat (interleaved), so that
    cache pressure from other work affects them alike.
    """
    from collisio.events.extractor import EventExtractor, ExtractorConfig

    best = dict.fromkeys(CORRECTIONS, float("inf"))
    for _ in range(repeat):
        for c in CORRECTIONS:
            cfg = ExtractorConfig(dt=dt, dump_interval=1, base_z=base_z, correction=c,
                                  precision=6, sample_every=0, density=density,
                                  n_particles=n_particles)
            ex = EventExtractor(cfg)
            t0 = time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for k, f in enumerate(frames):
                    ex.process(f)
                    if k % 500 == 499:
                        ex.flush()
            best[c] = min(best[c], time.process_time() - t0)
    return best


def _timing(frames: list, sidecar: dict, repeat: int) -> dict[str, float]:
    args = (float(sidecar["dt"]), float(sidecar["geometry"]["base_z"]),
            float(sidecar["material"]["density"]))
    _time_process(frames[:50], *args, 1)  # compile / load the caches
    return _time_process(frames, *args, repeat, n_particles=int(sidecar["n_particles"]))


def _end_to_end(full_txt: Path, g_txt: Path, tmp: Path, sidecar, repeat: int) -> float:
    """CPU time of extract() of the %g text (kinematic) over that of the %.15g text (none)."""
    from collisio.readers import open_dump

    best = {"full": float("inf"), "g": float("inf")}
    for _ in range(repeat):
        for key, path, c in (("full", full_txt, "none"), ("g", g_txt, "kinematic")):
            t0 = time.process_time()
            _events(open_dump(path), tmp / f"e2e_{key}", sidecar, c)
            best[key] = min(best[key], time.process_time() - t0)
    return best["g"] / best["full"] - 1.0


def bench_large(tmp: Path, natoms: int, nframes: int, repeat: int) -> dict:
    """Cost on large frames: make_dumps.py's synthetic slab, frames one step apart, at %g."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from make_dumps import frames as synthetic

    from collisio.readers import open_dump, write_dump

    g = tmp / "large_g.dump"
    write_dump(g, synthetic(natoms, nframes, interval=1), fmt="%g")
    frames = list(open_dump(g))
    args = (1e-5, 0.0, 2500.0)
    _time_process(frames[:3], *args, 1)
    t = _time_process(frames, *args, repeat)
    return {"natoms": natoms, "frames": nframes,
            "t_full_ms_per_frame": 1e3 * t["none"] / nframes,
            **{f"{c}_cost": t[c] / t["none"] - 1.0 for c in CORRECTIONS[1:]}}


def bench_run(run: Path, tmp: Path, repeat: int) -> dict:
    from collisio.readers import open_dump, write_dump
    from collisio.sidecar import load_sidecar

    sc = load_sidecar(run / "run.json")
    traj = run / "traj.dump.gz"
    g = tmp / f"{run.name}_g.dump"
    write_dump(g, open_dump(traj), fmt="%g")
    out: dict = {"run": run.name}
    fb, fe = _events(open_dump(traj), tmp / "full", sc, "none")
    out["frames"] = len(open_dump(g).steps)
    out["full"] = len(fb)
    for c in ("none", "hysteresis", "kinematic"):
        b, e = _events(open_dump(g), tmp / c, sc, c)
        out[c] = len(b)
        out[f"{c}_b0"], out[f"{c}_b1"] = _within(fb, b, 0), _within(fb, b, 1)
        out[f"{c}_e0"], out[f"{c}_e1"] = _within(fe, e, 0), _within(fe, e, 1)
        out[f"{c}_real"] = _within(b, fb, 1)  # begins that are real (within 1 step)
    t = _timing(list(open_dump(g)), sc, repeat)
    for c in CORRECTIONS[1:]:
        out[f"{c}_cost"] = t[c] / t["none"] - 1.0
    out["t_full_ms_per_frame"] = 1e3 * t["none"] / out["frames"]
    full_txt = tmp / f"{run.name}_15g.dump"
    write_dump(full_txt, open_dump(traj), fmt="%.15g")
    out["e2e_cost"] = _end_to_end(full_txt, g, tmp, sc, repeat)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", nargs="*", type=Path, default=[],
                    help="held-out run folders (collisio simulate output)")
    ap.add_argument("--no-fixtures", action="store_true", help="skip the bundled fixtures")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--large", type=int, nargs=2, default=(10_000, 30), metavar=("N", "FRAMES"),
                    help="synthetic large frames for the cost (0 0: skip)")
    a = ap.parse_args()
    runs = [] if a.no_fixtures else [(r, "tuning") for r in FIXTURES]
    runs += [(r, "held out") for r in a.runs]
    rows = []
    large = None
    with tempfile.TemporaryDirectory() as td:
        for run, role in runs:
            r = bench_run(run, Path(td), a.repeat)
            r["role"] = role
            rows.append(r)
            print(f"done {run}", flush=True)
        if a.large[0] > 0:
            large = bench_large(Path(td), a.large[0], a.large[1], a.repeat)

    def pct(x, ref):
        return f"{x} ({100 * (x / ref - 1):+.1f} %)"

    print("\n| run | role | frames | full | raw %g | hysteresis | kinematic |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['run']} | {r['role']} | {r['frames']} | {r['full']} | "
              f"{pct(r['none'], r['full'])} | {pct(r['hysteresis'], r['full'])} | "
              f"{pct(r['kinematic'], r['full'])} |")
    print("\nBegins (ends) of full precision matched by pair, within 0 / 1 step; "
          "'real': the correction's begins that match a full-precision one within 1 step")
    print("\n| run | hysteresis begins 0 / 1 | kinematic begins 0 / 1 | hysteresis ends 0 / 1 "
          "| kinematic ends 0 / 1 | real begins hyst / kin |")
    print("| --- | --- | --- | --- | --- | --- |")
    def f(r, c, k):
        return f"{100 * r[f'{c}_{k}0']:.1f} / {100 * r[f'{c}_{k}1']:.1f} %"

    for r in rows:
        print(f"| {r['run']} | {f(r, 'hysteresis', 'b')} | {f(r, 'kinematic', 'b')} | "
              f"{f(r, 'hysteresis', 'e')} | {f(r, 'kinematic', 'e')} | "
              f"{100 * r['hysteresis_real']:.1f} / {100 * r['kinematic_real']:.1f} % |")
    print("\nCost over the full-precision path on the same %g frames "
          "(EventExtractor.process, best of repeats)")
    print("\n| run | full precision, ms/frame | hysteresis | kinematic | end to end |")
    print("| --- | --- | --- | --- | --- |")
    if large is not None:
        large["run"] = (f"synthetic {large['natoms']} grains x {large['frames']} frames "
                        "(make_dumps.py, one step apart)")
        rows = [*rows, large]
    for r in rows:
        e2e = f"{100 * r['e2e_cost']:+.0f} %" if "e2e_cost" in r else ""
        print(f"| {r['run']} | {r['t_full_ms_per_frame']:.3f} | "
              f"{100 * r['hysteresis_cost']:+.0f} % | {100 * r['kinematic_cost']:+.0f} % | {e2e} |")


if __name__ == "__main__":
    main()
