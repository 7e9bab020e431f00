"""Fuzz: random mutations of a real LAMMPS dump through ``info`` and ``analyze``.

The base is the first frames of ``fixtures/lammps_features/si_units_time.dump`` (LAMMPS
2025.7.22: ``ITEM: UNITS``/``TIME`` items, 20 beads).  Each mutation damages bytes, lines,
tokens, counts, steps, boxes or header items, or truncates or compresses the file; each run
goes through :func:`collisio.cli.main.main` in this process and must end with exit code 0
(read) or 2 (one-line error): never an exception, a traceback, or another code.  The mutations
are drawn from a seeded generator, so a failure names its case and repeats exactly.
"""

from __future__ import annotations

import gzip
import random
import re

import pytest
from datafiles import LAMMPS_FEATURES

from collisio.cli.main import main

N_INFO = 2500  # mutations through `info` (a header pass and the first frame)
N_READ = 1500  # of those, also read to the end through every frame (what analyze reads)
N_ANALYZE = 60  # mutations through the whole `analyze`
SEED = 20261216

_SPECIAL = ["0", "-1", "1e999", "-1e999", "nan", "inf", "-inf", "abc", "", "1.5", "0x10",
            "9" * 30, "2e308", "1e-320", "18446744073709551616", "9223372036854775808",
            "-9223372036854775809", "1000000000", "1e9", "+", "-", ".", "e5", "1e", "--1"]


def _base() -> bytes:
    text = (LAMMPS_FEATURES / "si_units_time.dump").read_bytes()
    starts = [m.start() for m in re.finditer(rb"ITEM: TIME\n", text)]
    return text[: starts[6]]  # ITEM: UNITS, then 6 frames with their ITEM: TIME


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _mutate(rng: random.Random, data: bytes) -> tuple[str, bytes, bool]:
    """One random mutation: (description, bytes, gzip them)."""
    kind = rng.choice(["byte", "bytes", "line", "token", "count", "step", "box", "item",
                       "truncate", "crlf", "many"])
    lines = _lines(data)
    gz = rng.random() < 0.1
    if kind == "byte":
        k = rng.randrange(len(data))
        v = rng.randrange(256)
        return f"byte {k} -> {v}", data[:k] + bytes([v]) + data[k + 1 :], gz
    if kind == "bytes":
        k = rng.randrange(len(data))
        n = rng.randrange(1, 40)
        if rng.random() < 0.5:
            return f"delete bytes {k}:{k + n}", data[:k] + data[k + n :], gz
        junk = bytes(rng.randrange(256) for _ in range(n))
        return f"insert {n} bytes at {k}", data[:k] + junk + data[k:], gz
    if kind == "line":
        k = rng.randrange(len(lines))
        op = rng.choice(["delete", "duplicate", "swap", "move"])
        if op == "delete":
            del lines[k]
        elif op == "duplicate":
            lines.insert(k, lines[k])
        elif op == "swap":
            j = rng.randrange(len(lines))
            lines[k], lines[j] = lines[j], lines[k]
        else:
            lines.insert(rng.randrange(len(lines)), lines.pop(k))
        return f"{op} line {k}", b"\n".join(lines), gz
    if kind in ("token", "count", "step", "box", "item"):
        if kind == "token":
            cand = [k for k, s in enumerate(lines) if s and not s.startswith(b"ITEM")]
        elif kind == "count":
            cand = [k + 1 for k, s in enumerate(lines) if s.startswith(b"ITEM: NUMBER")]
        elif kind == "step":
            cand = [k + 1 for k, s in enumerate(lines) if s == b"ITEM: TIMESTEP"]
        elif kind == "box":
            cand = [k + d for k, s in enumerate(lines) if s.startswith(b"ITEM: BOX")
                    for d in (0, 1, 2, 3)]
        else:
            cand = [k + d for k, s in enumerate(lines)
                    if s.startswith((b"ITEM: UNITS", b"ITEM: TIME", b"ITEM: ATOMS"))
                    for d in (0, 1)]
        k = rng.choice(cand or range(len(lines)))
        k = min(k, len(lines) - 1)
        toks = lines[k].split(b" ")
        j = rng.randrange(len(toks))
        pool = _SPECIAL + [str(rng.randint(-5, 10**6)), "2" * rng.randint(1, 25),
                           "lj", "real", "furlong", "xy xz yz", "abc origin", "pp", "ITEM:"]
        toks[j] = rng.choice(pool).encode()
        if rng.random() < 0.2:
            toks.insert(j, rng.choice(pool).encode())
        lines[k] = b" ".join(toks)
        return f"{kind}: line {k} token {j} -> {lines[k][:60]!r}", b"\n".join(lines), gz
    if kind == "truncate":
        k = rng.randrange(len(data) + 1)
        return f"truncate at {k}", data[:k], gz
    if kind == "crlf":
        return "CRLF", data.replace(b"\n", b"\r\n"), gz
    desc, out = [], data
    for _ in range(rng.randint(2, 5)):
        d, out, _ = _mutate(rng, out)
        desc.append(d)
    return "; ".join(desc), out, gz


def _cases(n: int, seed: int):
    rng = random.Random(seed)
    base = _base()
    for k in range(n):
        desc, data, gz = _mutate(rng, base)
        if gz:
            data = gzip.compress(data)
            if rng.random() < 0.5:
                data = data[: rng.randrange(len(data) + 1)]
                desc += "; gzip, cut"
            else:
                desc += "; gzip"
        yield k, desc, data


def _run(argv, capsys) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def _check(code, err, desc, path):
    assert code in (0, 2), f"exit {code} for [{desc}] ({path})\n{err}"
    assert "Traceback" not in err, f"traceback for [{desc}] ({path})\n{err}"
    if code == 2:
        errors = [s for s in err.splitlines() if s.startswith("collisio: error: ")]
        assert len(errors) == 1, f"[{desc}]: {err}"


@pytest.mark.slow
def test_fuzz_info_and_reading(tmp_path, capsys):
    from collisio.readers import open_dump

    codes = {0: 0, 2: 0}
    for k, desc, data in _cases(N_INFO, SEED):
        path = tmp_path / f"m{k % 50}.dump"
        path.write_bytes(data)
        code, err = _run(["info", "--json", str(path)], capsys)
        _check(code, err, desc, path)
        codes[code] += 1
        if k < N_READ and code == 0:
            # every frame, parsed as analyze parses them: DumpFormatError at worst
            code2, err2 = _run_read(open_dump, str(path))
            assert code2 in (0, 2), f"[{desc}]: {err2}"
    # the mutations are not all harmless, nor all fatal
    assert codes[0] > N_INFO // 10 and codes[2] > N_INFO // 10, codes


def _run_read(open_dump, path):
    import warnings

    from collisio.errors import CollisioError
    from collisio.events.extractor import EventExtractor, ExtractorConfig

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traj = open_dump(path)
            ex = EventExtractor(ExtractorConfig(dt=1e-5, dump_interval=100, sample_every=0))
            for frame in traj:
                ex.process(frame)
            ex.flush()
    except CollisioError as e:
        return 2, str(e)
    return 0, ""


FLAGS = ["--dt", "1e-5", "--outlet-width", "0.004", "--outlet-center", "0.005",
         "--base-z", "0.0", "--density", "2500", "--json"]


@pytest.mark.slow
def test_fuzz_analyze(tmp_path, capsys):
    codes = {0: 0, 2: 0}
    for k, desc, data in _cases(N_ANALYZE, SEED + 1):
        path = tmp_path / f"a{k}" / "d.dump"
        path.parent.mkdir()
        path.write_bytes(data)
        code, err = _run(["-q", "analyze", str(path), "-o", str(tmp_path / f"o{k}"), *FLAGS],
                         capsys)
        _check(code, err, desc, path)
        codes[code] += 1
    assert codes[0] > 0 and codes[2] > 0, codes
