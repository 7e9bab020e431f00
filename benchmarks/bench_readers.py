"""Reader throughput: collisio vs OVITO, pandas and MDAnalysis on the same file, in one run.

Run ``python benchmarks/make_dumps.py`` first (10,000 disks x 200 frames, ``%g``
and ``%.15g``, plain and gz, in ``benchmarks/data/``), then::

    python benchmarks/bench_readers.py [--frames 40] [--repeat 3] [--only threads gz]

The machine is shared, so every reader is timed ``--repeat`` times,
interleaved, and the best run is reported, with its wall-clock MB/s and its
MB per CPU-second (``time.process_time`` of the whole process, all threads:
the fair "per core" figure) and its CPU/wall (the cores it kept busy: a
two-thread figure below 2 on a loaded machine says the cores were not free).
Ratios are taken between readers of the same run.

Sections:

1. one core, ``%g`` and ``%.15g`` text, on a file of the first ``--frames``
   frames (every reader opens and reads that whole file, including its own
   frame scan): collisio (``threads=1``), OVITO ``import_file`` + ``compute``
   of every frame, pandas ``read_csv`` per frame (the file's bytes split at
   ``ITEM: TIMESTEP``; C engine), MDAnalysis ``DumpReader``;
2. two threads: collisio ``threads=2`` vs ``threads=1`` on the full file,
   and the ceiling the two cores give to work that shares nothing: two
   independent ``threads=1`` processes reading the file at once;
3. gz: collisio on the ``.gz`` (1 and 2 threads) vs decompression alone
   (isal ``igzip``, zlib-ng ``gzip_ng``, the stdlib ``gzip``); with
   ``threads=2`` one worker decompresses a block while the other parses one;
4. memory: peak RSS of a fresh process iterating the first 50 frames and all
   200 frames of the same dump, plain and gz, 1 and 2 threads.
"""

from __future__ import annotations

import argparse
import gzip
import io
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
MARKER = b"ITEM: TIMESTEP"
SECTIONS = ("peers", "threads", "gz", "memory")


def _mb(path: str) -> float:
    return os.path.getsize(path) / 1e6


def _decompressed_mb(path: str) -> float:
    from isal import igzip

    n = 0
    with igzip.open(path, "rb") as f:
        while b := f.read(1 << 22):
            n += len(b)
    return n / 1e6


# ----------------------------------------------------------------------------- readers
def read_collisio(path: str, threads: int = 1) -> int:
    from collisio.readers import open_dump

    n = 0
    for frame in open_dump(path).iter_frames(threads=threads):
        n += frame.natoms
    return n


def read_ovito(path: str) -> int:
    from ovito.io import import_file

    pipeline = import_file(path)
    n = 0
    for i in range(pipeline.source.num_frames):
        data = pipeline.source.compute(i)
        n += data.particles.count
    return n


def read_pandas(path: str) -> int:
    import pandas as pd

    with open(path, "rb") as f:
        text = f.read()
    n = 0
    start = 0
    while start < len(text):
        nxt = text.find(b"\n" + MARKER, start + 1)
        end = len(text) if nxt < 0 else nxt + 1
        frame = text[start:end]
        body = 0
        for _ in range(9):  # TIMESTEP, step, NUMBER, n, BOX, 3 bounds, ATOMS
            body = frame.index(b"\n", body) + 1
        df = pd.read_csv(io.BytesIO(frame[body:]), sep=r"\s+", header=None, engine="c")
        n += len(df)
        start = end
    return n


def read_mdanalysis(path: str) -> int:
    import warnings

    from MDAnalysis.coordinates.LAMMPS import DumpReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = DumpReader(path)
        n = 0
        for ts in reader:
            n += ts.n_atoms
        reader.close()
    return n


def decompress_isal(path: str) -> int:
    from isal import igzip

    n = 0
    with igzip.open(path, "rb") as f:
        while b := f.read(1 << 22):
            n += len(b)
    return n


def decompress_zlibng(path: str) -> int:
    from zlib_ng import gzip_ng

    n = 0
    with gzip_ng.open(path, "rb") as f:
        while b := f.read(1 << 22):
            n += len(b)
    return n


def decompress_gzip(path: str) -> int:
    n = 0
    with gzip.open(path, "rb") as f:
        while b := f.read(1 << 22):
            n += len(b)
    return n


# ----------------------------------------------------------------------------- timing
def timed(fn: Callable[[], int]) -> tuple[float, float, int]:
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def compare(cases: dict[str, Callable[[], int]], mb: float, repeat: int) -> dict[str, tuple]:
    """Best run of each case over interleaved repeats.

    Returns, per case, (MB/s wall of the fastest run, MB per CPU-second of the
    cheapest run, particle count, CPU/wall of the fastest run: how many cores
    it kept busy).
    """
    best: dict[str, list[float]] = {k: [np.inf, np.inf, 0.0] for k in cases}
    counts: dict[str, int] = {}
    for _ in range(repeat):
        for name, fn in cases.items():
            wall, cpu, n = timed(fn)
            if wall < best[name][0]:
                best[name][0] = wall
                best[name][2] = cpu / wall
            best[name][1] = min(best[name][1], cpu)
            counts[name] = n
    return {k: (mb / w, mb / c, counts[k], u) for k, (w, c, u) in best.items()}


def table(title: str, res: dict[str, tuple], ref: str) -> None:
    print(f"\n## {title}")
    print(
        f"{'reader':<36}{'MB/s wall':>11}{'MB/CPU-s':>11}{'CPU/wall':>10}"
        f"{'ref/this wall':>15}{'ref/this CPU':>14}"
    )
    rw, rc = res[ref][0], res[ref][1]
    for name, (w, c, _, u) in res.items():
        print(f"{name:<36}{w:>11.1f}{c:>11.1f}{u:>10.2f}{rw / w:>15.2f}{rc / c:>14.2f}")


# Two independent processes reading the same file at once, started together
# after their imports and numba cache load: what the two cores give to work
# that shares nothing (the ceiling of any two-thread speed-up on this machine).
_PAIR = """
import sys, time
from collisio.readers import open_dump
path, t_start = sys.argv[1], float(sys.argv[2])
for f in open_dump(path)[:1]:
    pass
while time.time() < t_start:
    time.sleep(0.001)
n = sum(f.natoms for f in open_dump(path).iter_frames(threads=1))
print(n, time.time(), t_start)
"""


def at_once(script: str, argvs: list[list[str]]) -> list[list[str]]:
    """Run `script` in one process per argument list, all at once; each gets, after
    its own arguments, a start time 4 s ahead (for its imports and numba cache load)
    and waits for it.  Returns each process's printed words."""
    t_start = time.time() + 4.0
    procs = [
        subprocess.Popen([sys.executable, "-c", script, *argv, repr(t_start)],
                         stdout=subprocess.PIPE, text=True)
        for argv in argvs
    ]
    outs = [p.communicate()[0].split() for p in procs]
    if any(p.returncode for p in procs):
        raise RuntimeError("a benchmark subprocess failed")
    return outs


def two_processes(path: str) -> tuple[float, int]:
    """Wall seconds for two ``threads=1`` processes to read `path` at once, and
    the particle-frames each read."""
    outs = at_once(_PAIR, [[path], [path]])
    return max(float(o[1]) - float(o[2]) for o in outs), int(outs[0][0])


# Decompression and parsing at the same time, one process each, both looping over
# their file until a common deadline: their speeds while the other core is busy,
# which is what the two workers of a threads=2 gz read get.
_BUSY = """
import os, sys, time
from collisio.readers import open_dump
from isal import igzip
what, path, seconds, t_start = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
t_end = t_start + seconds
for f in open_dump(path)[:1]:
    pass
while time.time() < t_start:
    time.sleep(0.001)
n = 0
while time.time() < t_end:
    if what == "decompress":
        with igzip.open(path, "rb") as g:
            while b := g.read(1 << 22):
                n += len(b)
    else:
        for f in open_dump(path).iter_frames(threads=1):
            pass
        n += os.path.getsize(path)
print(n, time.time() - t_start)
"""


def both_busy(gz: str, text: str, seconds: float = 4.0) -> tuple[float, float]:
    """MB/s of isal decompressing `gz` and of collisio parsing `text` while they
    run at once in two processes."""
    outs = at_once(_BUSY, [["decompress", gz, repr(seconds)], ["parse", text, repr(seconds)]])
    return tuple(int(o[0]) / 1e6 / float(o[1]) for o in outs)  # type: ignore[return-value]


def subset(src: str, frames: int, dst: str) -> str:
    """Copy the first `frames` frames of `src` to `dst` (byte-exact)."""
    from collisio.readers import open_dump

    traj = open_dump(src)
    idx = traj._index_arrays()
    end = int(idx["offset"][frames]) if frames < len(traj) else os.path.getsize(src)
    with open(src, "rb") as fi, open(dst, "wb") as fo:
        fo.write(fi.read(end))
    return dst


# VmHWM (peak resident set of this process image, KiB), not ru_maxrss: the latter
# survives execve and would report the benchmark parent's own peak.
_RSS = """
import sys
from collisio.readers import open_dump
n = 0
for f in open_dump(sys.argv[1]).iter_frames(threads=int(sys.argv[2])):
    n += f.natoms
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0].split()[1]
print(n, hwm)
"""


def peak_rss(path: str, threads: int) -> tuple[int, int]:
    out = subprocess.run(
        [sys.executable, "-c", _RSS, path, str(threads)], capture_output=True, text=True, check=True
    ).stdout.split()
    return int(out[0]), int(out[1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--natoms", type=int, default=10_000)
    ap.add_argument("--frames", type=int, default=40, help="frames of the peer comparison file")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-mdanalysis", action="store_true")
    ap.add_argument(
        "--only",
        nargs="+",
        choices=SECTIONS,
        default=list(SECTIONS),
        help="sections to run (default: all)",
    )
    args = ap.parse_args(argv)
    g = os.path.join(DATA, f"silo_{args.natoms}_g.liggghts")
    g15 = os.path.join(DATA, f"silo_{args.natoms}_15g.liggghts")
    for p in (g, g15, g + ".gz"):
        if not os.path.exists(p):
            sys.exit(f"{p} is missing: run python benchmarks/make_dumps.py first")
    print(f"# collisio reader benchmark  (load average before: {os.getloadavg()})")
    read_collisio(subset(g, 2, os.path.join(DATA, "_warm.liggghts")))  # numba cache load

    # 1. one core vs peers
    if "peers" in args.only:
        for label, src in (("%g", g), ("%.15g", g15)):
            path = subset(src, args.frames, os.path.join(DATA, f"_bench_{args.frames}.liggghts"))
            cases: dict[str, Callable[[], int]] = {
                "collisio threads=1": lambda p=path: read_collisio(p, 1),
                "OVITO import_file+compute": lambda p=path: read_ovito(p),
                "pandas read_csv per frame": lambda p=path: read_pandas(p),
            }
            if not args.skip_mdanalysis:
                cases["MDAnalysis DumpReader"] = lambda p=path: read_mdanalysis(p)
            res = compare(cases, _mb(path), args.repeat)
            counts = {k: v[2] for k, v in res.items()}
            assert len(set(counts.values())) == 1, counts  # every reader saw every particle
            table(
                f"one core, {label} text, {args.frames} frames x {args.natoms} particles, "
                f"{_mb(path):.1f} MB (ratios: collisio / peer)",
                res,
                "collisio threads=1",
            )
            print("   ratio rows read as collisio's throughput over the peer's: want OVITO >= 1.3,")
            print("   MDAnalysis >= 10, pandas >= 2")

    # 2. two threads
    if "threads" in args.only:
        cases = {
            "collisio threads=1": lambda: read_collisio(g, 1),
            "collisio threads=2": lambda: read_collisio(g, 2),
        }
        res: dict[str, tuple] = {}
        pair = np.inf
        for _ in range(args.repeat):  # the pair interleaved with the others: same conditions
            for name, (w, c, n, u) in compare(cases, _mb(g), 1).items():
                old = res.get(name, (0.0, 0.0, n, 0.0))  # best wall with its CPU/wall
                best_c = max(c, old[1])
                res[name] = (w, best_c, n, u) if w > old[0] else (old[0], best_c, n, old[3])
            pair = min(pair, two_processes(g)[0])
        table(f"two threads, %g text, full file {_mb(g):.0f} MB", res, "collisio threads=1")
        one, two = res["collisio threads=1"][0], res["collisio threads=2"][0]
        both = 2 * _mb(g) / pair
        print(f"{'2 processes x threads=1, at once':<36}{both:>11.1f}   (MB/s of both together)")
        print(f"   speed-up threads=2 / threads=1 (wall): {two / one:.2f}x")
        print(
            f"   two independent processes give {both / one:.2f}x one: the cores' ceiling; "
            f"threads=2 reaches {two / both:.0%} of it"
        )

    # 3. gz
    if "gz" in args.only:
        gz_section(g + ".gz", args.repeat)

    # 4. memory
    if "memory" in args.only:
        memory_section(g)
    for p in (
        os.path.join(DATA, f"_bench_{args.frames}.liggghts"),
        os.path.join(DATA, "_warm.liggghts"),
    ):
        if os.path.exists(p):
            os.remove(p)
    print(f"\n# load average after: {os.getloadavg()}")


def gz_section(gz: str, repeat: int) -> None:
    """collisio on a .gz vs decompression alone."""
    mb = _decompressed_mb(gz)
    text = gz[: -len(".gz")]
    cases = {
        "decompress only: isal igzip": lambda: decompress_isal(gz),
        "parse only: collisio on the text": lambda: read_collisio(text, 1),
        "collisio gz threads=1": lambda: read_collisio(gz, 1),
        "collisio gz threads=2": lambda: read_collisio(gz, 2),
        "decompress only: stdlib gzip": lambda: decompress_gzip(gz),
    }
    try:
        import zlib_ng  # noqa: F401

        cases["decompress only: zlib-ng"] = lambda: decompress_zlibng(gz)
    except ImportError:
        pass
    res = compare(cases, mb, repeat)
    table(
        f"gz, %g, {_mb(gz):.0f} MB compressed, {mb:.0f} MB text "
        "(MB/s of text; ratios: isal / this)",
        res,
        "decompress only: isal igzip",
    )
    isal = res["decompress only: isal igzip"]
    print(
        "   collisio gz threads=2 takes "
        f"{isal[0] / res['collisio gz threads=2'][0]:.2f}x "
        "the time of isal decompression alone (want <= 1.2)"
    )
    # Decompression is one serial stream; parsing can be spread.  With two free
    # cores the best wall time is max(D, (D + P) / 2) for D, P the CPU-seconds
    # of decompressing and of parsing, measured above (MB per CPU-second).
    d, p = 1.0 / isal[1], 1.0 / res["parse only: collisio on the text"][1]
    print(
        f"   bound with two perfectly free cores: max(D, (D + P) / 2) / D = "
        f"{max(d, (d + p) / 2) / d:.2f}x  (D = {d * 1e3:.2f} ms/MB decompress, "
        f"P = {p * 1e3:.2f} ms/MB parse, CPU time)"
    )
    dz, pz = both_busy(gz, text)
    d2, p2 = 1.0 / dz, 1.0 / pz
    print(
        f"   bound with both cores busy, as threads=2 keeps them: (D' + P') / 2 / D = "
        f"{(d2 + p2) / 2 / d:.2f}x  (D' = {d2 * 1e3:.2f} ms/MB decompress and "
        f"P' = {p2 * 1e3:.2f} ms/MB parse, measured at once in two processes: "
        f"{d2 / d:.2f}x and {p2 / p:.2f}x their times alone)"
    )


def memory_section(g: str) -> None:
    """Peak RSS at two file lengths, plain and gz."""
    from isal import igzip

    short = subset(g, 50, os.path.join(DATA, "_rss_50.liggghts"))
    short_gz = short + ".gz"
    with open(short, "rb") as fi, igzip.open(short_gz, "wb", compresslevel=1) as fo:
        fo.write(fi.read())
    print("\n## memory: peak RSS of a fresh process iterating a dump")
    for kind, (a, b) in (("text", (short, g)), ("gz", (short_gz, g + ".gz"))):
        for threads in (1, 2):
            for label, p in (("50 frames", a), ("200 frames", b)):
                n, rss = peak_rss(p, threads)
                print(
                    f"   {kind:>4} threads={threads} {label:>10} ({_mb(p):6.0f} MB on disk): "
                    f"{rss / 1024:7.1f} MiB peak RSS ({n} particle-frames)"
                )
    os.remove(short)
    os.remove(short_gz)


if __name__ == "__main__":
    main()
