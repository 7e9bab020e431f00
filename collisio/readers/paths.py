"""Expanding the paths a user gives (files, globs, lists, run folders) into dump files.

No numba here.  A run folder's trajectory is recognised by content
(:func:`find_trajectory`); which files a collisio sidecar names is the
caller's business (the sidecar knows its ``dumps.trajectory.files``).
"""

from __future__ import annotations

import glob as _glob
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from collisio.errors import DumpFormatError

__all__ = ["DumpKind", "PathArg", "expand_paths", "find_trajectory", "sniff_dump"]

PathArg = str | os.PathLike[str] | Iterable[str | os.PathLike[str]]


def expand_paths(paths: PathArg) -> list[str]:
    """Expand a path, a glob or a list of either into a list of existing files.

    Raises
    ------
    DumpFormatError
        When a path does not exist or a glob matches nothing.
    """
    items = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    out: list[str] = []
    for item in items:
        p = os.fspath(item)
        if _glob.has_magic(p) and not os.path.exists(p):
            hits = sorted(_glob.glob(p))
            if not hits:
                raise DumpFormatError(p, None, "the glob matches no file; check the pattern")
            out.extend(hits)
        elif os.path.isfile(p):
            out.append(p)
        else:
            raise DumpFormatError(p, None, "no such file; check the path")
    if not out:
        raise DumpFormatError("<none>", None, "no dump file given")
    return out


# ------------------------------------------------------------------ run folders
#: Bytes read from the head of a file to recognise a dump.
SNIFF_BYTES = 1 << 16
#: Bytes read at most while looking for the second frame of a dump (its step interval).
INTERVAL_BYTES = 1 << 26
#: A per-atom dump whose step interval is at least this many times the densest one's is a
#: sparse snapshot dump (e.g. the deck's ``sparse.dump``), not the trajectory.
SPARSE_FACTOR = 100

_POSITIONS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))


@dataclass(frozen=True)
class DumpKind:
    """What a file is, from its content.

    Attributes
    ----------
    kind : {"atoms", "local"}
        A per-atom ``dump custom``/``atom`` file, or a ``dump local`` one.
    first_step : int
        The first frame's timestep.
    columns : tuple of str
        The ``ITEM: ATOMS`` / ``ITEM: ENTRIES`` column names.
    """

    kind: str
    first_step: int
    columns: tuple[str, ...]

    @property
    def is_trajectory(self) -> bool:
        """A per-atom dump with ids, positions and velocities (what the analysis needs)."""
        cols = set(self.columns)
        return (self.kind == "atoms" and "id" in cols and {"vx", "vy", "vz"} <= cols
                and any(set(p) <= cols for p in _POSITIONS))


def sniff_dump(path: str | os.PathLike[str]) -> DumpKind | None:
    """Recognise a LIGGGHTS/LAMMPS dump by its first frame's header (None: not a dump).

    Plain, gz, bz2 and xz files are recognised by content, whatever their name.
    """
    from collisio.readers._io import open_bytes

    try:
        with open_bytes(path) as fh:
            head = fh.read(SNIFF_BYTES)
    except (OSError, EOFError, ValueError):
        return None
    lines = head.lstrip().split(b"\n", 64)
    k = 0  # LAMMPS writes ITEM: UNITS (once) and ITEM: TIME before ITEM: TIMESTEP
    while k + 1 < len(lines) and lines[k].strip() in (b"ITEM: UNITS", b"ITEM: TIME"):
        k += 2
    if len(lines) < k + 3 or lines[k].strip() != b"ITEM: TIMESTEP":
        return None
    try:
        step = int(lines[k + 1].split()[0])
    except (ValueError, IndexError):
        return None
    for line in lines[k + 2:]:
        text = line.strip()
        for item, kind in ((b"ITEM: ATOMS", "atoms"), (b"ITEM: ENTRIES", "local")):
            if text.startswith(item):
                cols = tuple(c.decode(errors="replace") for c in text[len(item):].split())
                return DumpKind(kind, step, cols)
    return None


def _second_step(path: str) -> int | None:
    """The timestep of the second frame of a dump file (None: it holds one frame)."""
    from collisio.readers._io import open_bytes

    marker = b"ITEM: TIMESTEP"
    buf = b""
    seen = 0
    started = False  # the first frame's marker seen (after ITEM: UNITS/TIME, if any)
    with open_bytes(path) as fh:
        while seen < INTERVAL_BYTES:
            chunk = fh.read(1 << 20)
            if not chunk:
                return None
            seen += len(chunk)
            buf += chunk
            if not started:
                k = 0 if buf.startswith(marker) else buf.find(b"\n" + marker) + 1
                if k == 0 and not buf.startswith(marker):
                    buf = buf[-256:]
                    continue
                started, buf = True, buf[k:]
            at = buf.find(b"\n" + marker, 1)
            if at >= 0:
                rest = buf[at + 1 + len(marker):].lstrip(b"\r\n ").split(b"\n", 1)
                if len(rest) == 2 or not chunk:
                    try:
                        return int(rest[0].split()[0])
                    except (ValueError, IndexError):
                        return None
            buf = buf[-256:] if at < 0 else buf
    return None


def _series_key(name: str) -> str:
    """A file name with its digit runs replaced: files of one dump series share it."""
    return re.sub(r"\d+", "#", name)


def _interval(files: list[str], kinds: dict[str, DumpKind]) -> int | None:
    """Step interval of a candidate trajectory (one file, or a series of files)."""
    if len(files) > 1:
        steps = sorted(kinds[f].first_step for f in files)
        return steps[1] - steps[0] if steps[1] > steps[0] else None
    second = _second_step(files[0])
    first = kinds[files[0]].first_step
    return second - first if second is not None and second > first else None


def find_trajectory(folder: str | os.PathLike[str]) -> list[str]:
    """The trajectory dump file(s) of a run folder, recognised by content.

    Every file of the folder (not its subfolders) is sniffed: logs, decks,
    meshes and text series are not dumps; ``dump local`` files (contact lists)
    and per-atom dumps without ids, positions and velocities (e.g. wall-force
    dumps) are not trajectories.  Files whose names differ only in their
    digits form one series (``dump.1000.liggghts``, ``dump.2000.liggghts``).
    Of several candidates, those whose step interval is at least
    :data:`SPARSE_FACTOR` times the densest one's are sparse snapshot dumps and
    are left out.

    Returns
    -------
    list of str
        The trajectory's files (one series), sorted by first step.

    Raises
    ------
    DumpFormatError
        When the folder holds no trajectory, or several candidates (listed).
    """
    root = Path(folder)
    kinds: dict[str, DumpKind] = {}
    seen_dumps: list[str] = []
    for p in sorted(root.iterdir()):
        if p.name.startswith(".") or not p.is_file():
            continue
        kind = sniff_dump(p)
        if kind is None:
            continue
        seen_dumps.append(p.name)
        if kind.is_trajectory:
            kinds[str(p)] = kind
    groups: dict[str, list[str]] = {}
    for f in kinds:
        groups.setdefault(_series_key(Path(f).name), []).append(f)
    if not groups:
        what = (f"its dumps ({', '.join(seen_dumps)}) have no id, x y z and vx vy vz columns"
                if seen_dumps else "no file in it is a LIGGGHTS/LAMMPS dump")
        raise DumpFormatError(str(root), None,
                              f"no trajectory dump in this run folder: {what}; "
                              "give the dump files instead")
    cands = [sorted(g, key=lambda f: kinds[f].first_step) for g in groups.values()]
    if len(cands) > 1:
        intervals = [_interval(g, kinds) for g in cands]
        known = [i for i in intervals if i is not None]
        if known:
            finest = min(known)
            cands = [g for g, i in zip(cands, intervals, strict=True)
                     if i is None or i < SPARSE_FACTOR * finest]
    if len(cands) > 1:
        listed = "; ".join(Path(g[0]).name + (f" (+{len(g) - 1} files)" if len(g) > 1 else "")
                           for g in cands)
        raise DumpFormatError(str(root), None,
                              f"several candidate trajectories in this run folder: {listed}; "
                              "give the dump files of one of them")
    return cands[0]
