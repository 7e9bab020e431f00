"""Benchmark (not a test): the cost of the ``%g`` correction over the full-precision path.

Issue #15's target: the ``%g`` (kinematic) correction costs at most 20 % over
``--correction none`` on the same ``%g`` frames.  For each input this prints,
measured side by side in one run (interleaved, best of ``--repeat``, CPU seconds
user + system, not wall time: the machine is shared):

* **extraction only**: ``EventExtractor.process`` over the frames, parsed
  beforehand and held in memory, with ``correction="kinematic"`` and with
  ``correction="none"`` (CPU time of this process); ms per frame, frames/s and
  the ratio kinematic / none;
* **whole process**: ``collisio analyze DUMP --json --correction kinematic``
  against ``--correction none`` (fresh output folders; CPU of the child from
  ``wait4``: start-up, parsing, extraction, store and projection included);
  seconds, MB/s of dump text and the ratio.

Inputs (each skipped when missing):

``big``
    The first ``--big-frames`` frames (default 50) of the 10,000-grain ``%g``
    benchmark dump ``benchmarks/data/silo_10000_g.liggghts`` (flags of
    ``bench_analyze.py``).
``fixture``
    ``fixtures/silo_D6_flow/traj.dump.gz`` (printed at ``%.15g``), re-printed at
    ``%g`` with :func:`collisio.readers.write_dump`; its ``run.json`` as sidecar.
``region``
    The every-step region dump ``benchmarks/data/region_D5_flow300000_rec4000/
    traj.dump.gz`` (or ``--region PATH``), re-printed at ``%g`` likewise.
``steps``
    ``--steps-frames`` (default 30) frames of 10,000 grains one step apart
    (``make_dumps.py``'s synthetic slab at ``interval=1``, written at ``%g``): the
    big-frame path with the motion carried and the begins back-dated (the other
    big dump is 1000 steps apart, so nothing is carried there).

Usage::

    .venv/bin/python benchmarks/bench_correction.py [--repeat 3] [--big-frames 50]
        [--only big fixture region steps] [--no-process] [--no-extraction]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_analyze import (  # noqa: E402
    BIG_FLAGS,
    DATA,
    REPO,
    head_frames,
    load_average,
    run_process,
)

CORRECTIONS = ("none", "kinematic")


def reprint_g(src: Path, dst: Path) -> Path:
    """``src`` re-printed at LIGGGHTS's default ``%g`` (6 significant digits), plain text."""
    from collisio.readers import open_dump, write_dump

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_dump(dst, open_dump(src), fmt="%g")
    return dst


def _config_args(flags: list[str], sidecar: Path | None) -> dict:
    """ExtractorConfig keywords of an input: from the sidecar, else from the CLI flags."""
    if sidecar is not None:
        from collisio.sidecar import load_sidecar

        sc = load_sidecar(sidecar)
        return {"dt": float(sc["dt"]), "base_z": float(sc["geometry"]["base_z"]),
                "density": float(sc["material"]["density"]),
                "n_particles": int(sc["n_particles"]),
                "outlet_center_x": float(sc["geometry"]["outlet_center_x"]),
                "outlet_width": float(sc["geometry"]["outlet_width"])}
    f = dict(zip(flags[::2], flags[1::2], strict=True))
    return {"dt": float(f["--dt"]), "base_z": float(f["--base-z"]),
            "density": float(f["--density"]), "outlet_center_x": float(f["--outlet-center"]),
            "outlet_width": float(f["--outlet-width"])}


def dump_interval(frames: list) -> int:
    """The most common step difference of the frames (1 for a single frame)."""
    import numpy as np

    d = np.diff(np.array([f.step for f in frames], dtype=np.int64))
    if not d.size:
        return 1
    v, c = np.unique(d, return_counts=True)
    return int(v[np.argmax(c)])


def time_extraction(frames: list, args: dict, repeat: int) -> dict[str, float]:
    """Best CPU seconds of ``EventExtractor.process`` over ``frames``, per correction."""
    from collisio.events.extractor import EventExtractor, ExtractorConfig

    interval = dump_interval(frames)

    best = dict.fromkeys(CORRECTIONS, float("inf"))
    for r in range(repeat + 1):  # the first round loads the numba caches (not counted)
        for c in CORRECTIONS:
            cfg = ExtractorConfig(dump_interval=interval, correction=c, precision=6, sample_every=0,
                                  **args)
            ex = EventExtractor(cfg)
            todo = frames if r else frames[:3]
            t0 = time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for k, fr in enumerate(todo):
                    ex.process(fr)
                    if k % 500 == 499:
                        ex.flush()
                ex.flush()
            if r:
                best[c] = min(best[c], time.process_time() - t0)
    return best


def time_process(dump: Path, flags: list[str], work: Path, repeat: int) -> dict[str, float]:
    """Best CPU seconds of ``collisio analyze --json`` per correction (fresh output)."""
    exe = str(Path(sys.executable).with_name("collisio"))
    best = dict.fromkeys(CORRECTIONS, float("inf"))
    for _ in range(repeat):
        for c in CORRECTIONS:
            out = work / f"analyze_{c}"
            shutil.rmtree(out, ignore_errors=True)
            cmd = [exe, "analyze", str(dump), "-o", str(out), "--json", "--correction", c,
                   *flags]
            best[c] = min(best[c], run_process(cmd)[2])  # CPU seconds
    return best


def prepare(name: str, work: Path, ns) -> tuple[Path, list[str], Path | None] | None:
    """The ``%g`` text dump of an input, its analyze flags and sidecar (None: missing)."""
    if name == "big":
        src = ns.big
        if not src.exists():
            return None
        return head_frames(src, work / "big_g.liggghts", ns.big_frames), BIG_FLAGS, None
    if name == "steps":
        from make_dumps import frames as synthetic

        from collisio.readers import write_dump

        dst = work / "steps_g.liggghts"
        write_dump(dst, synthetic(10_000, ns.steps_frames, interval=1), fmt="%g")
        return dst, BIG_FLAGS, None
    src = ns.fixture if name == "fixture" else ns.region
    if src is None or not src.exists():
        return None
    sidecar = src.parent / "run.json"
    if not sidecar.exists():
        return None
    return reprint_g(src, work / f"{name}_g.dump"), ["--sidecar", str(sidecar)], sidecar


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", type=Path, default=DATA / "silo_10000_g.liggghts")
    ap.add_argument("--big-frames", type=int, default=50)
    ap.add_argument("--fixture", type=Path,
                    default=REPO / "fixtures" / "silo_D6_flow" / "traj.dump.gz")
    ap.add_argument("--region", type=Path,
                    default=DATA / "region_D5_flow300000_rec4000" / "traj.dump.gz")
    ap.add_argument("--steps-frames", type=int, default=30)
    ap.add_argument("--only", nargs="*", default=["big", "fixture", "region", "steps"],
                    choices=["big", "fixture", "region", "steps"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-process", action="store_true", help="skip the whole-process rows")
    ap.add_argument("--no-extraction", action="store_true", help="skip the extraction rows")
    ns = ap.parse_args(argv)
    from collisio.readers import open_dump

    work = Path(tempfile.mkdtemp(prefix="collisio-bench-corr-"))
    try:
        for name in ns.only:
            got = prepare(name, work, ns)
            if got is None:
                print(f"{name:8s} skipped (input missing)", flush=True)
                continue
            dump, flags, sidecar = got
            mb = dump.stat().st_size / 1e6
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                frames = list(open_dump(dump))
            nf = len(frames)
            natoms = sum(f.natoms for f in frames) / max(nf, 1)
            load = load_average()
            print(f"{name:8s} {nf} frames x {natoms:.0f} grains, {mb:.1f} MB %g text  "
                  f"(load {load})", flush=True)
            if not ns.no_extraction:
                t = time_extraction(frames, _config_args(flags, sidecar), ns.repeat)
                print(f"  extraction  none {1e3 * t['none'] / nf:8.3f} ms/frame "
                      f"({nf / t['none']:8.0f} frames/s)  kinematic "
                      f"{1e3 * t['kinematic'] / nf:8.3f} ms/frame "
                      f"({nf / t['kinematic']:8.0f} frames/s)  "
                      f"ratio {t['kinematic'] / t['none']:.3f}", flush=True)
            del frames
            if not ns.no_process:
                t = time_process(dump, flags, work, ns.repeat)
                print(f"  process     none {t['none']:8.2f} s CPU ({mb / t['none']:6.1f} MB/s)  "
                      f"kinematic {t['kinematic']:8.2f} s CPU "
                      f"({mb / t['kinematic']:6.1f} MB/s)  "
                      f"ratio {t['kinematic'] / t['none']:.3f}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
