"""Run the bundled silo deck with the real LIGGGHTS and write the run's sidecar.

:func:`simulate` writes ``in.silo`` and ``base.stl`` into the run folder, runs
``liggghts`` (or ``mpirun -np N liggghts``) there, follows its screen output
for progress and errors, filters the contact list to the dumped particles,
gzips the dumps and finally writes ``run.json``.  The sidecar is written last,
so its presence marks a finished run.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import resource
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from collisio import __version__
from collisio.decks.deck import (
    CONTACT_COLUMNS,
    TRAJ_COLUMNS,
    WALL_COLUMNS,
    DeckFiles,
    box_bounds,
    record_region,
    render_deck,
    write_base_stl,
)
from collisio.decks.params import SiloParams
from collisio.errors import ParameterError, SimulationError
from collisio.sidecar import SIDECAR_NAME, write_sidecar

log = logging.getLogger(__name__)

__all__ = ["Progress", "simulate", "is_finished", "liggghts_command", "parse_screen_line"]

#: Outputs of a run; removed before a rerun so a killed run restarts cleanly.
_OUTPUTS = ("traj.dump", "sparse.dump", "walls.dump", "contacts.dump", "contacts.raw.dump",
            "energy.txt", "clogs.txt", "log.liggghts", "screen.txt")


@dataclass(frozen=True)
class Progress:
    """One progress report parsed from the LIGGGHTS screen output.

    Attributes
    ----------
    step : int
        Current LIGGGHTS timestep.
    stage : str
        ``fill``, ``settle``, ``flow``, ``record`` or ``done``.
    total_steps : int
        Estimated steps of the whole run (the settle stage's length is unknown
        beforehand and counted as one chunk until it ends).
    kinetic_energy : float or None
        Total kinetic energy (J) at ``step`` when the line carried it.
    """

    step: int
    stage: str
    total_steps: int
    kinetic_energy: float | None = None


def liggghts_command(np: int = 1, *, liggghts: str = "liggghts", mpirun: str = "mpirun",
                     deck: str = "in.silo", log: str = "log.liggghts") -> list[str]:
    """The command line that runs the deck, with ``stdbuf -o0`` so error text is not lost.

    Parameters
    ----------
    np : int
        MPI ranks; 1 runs LIGGGHTS serially without mpirun.
    liggghts, mpirun : str
        Executables (names on PATH or paths).

    Raises
    ------
    SimulationError
        When an executable is missing.
    ParameterError
        When ``np`` < 1.
    """
    if not isinstance(np, int) or np < 1:
        raise ParameterError(f"np={np!r}: the number of MPI ranks must be an integer >= 1")
    exe = shutil.which(liggghts)
    if exe is None:
        raise SimulationError(f"LIGGGHTS executable {liggghts!r} not found on PATH; install it "
                              "with `apt-get install -y liggghts` or pass its path")
    cmd = [exe, "-in", deck, "-log", log]
    if np > 1:
        mpi = shutil.which(mpirun)
        if mpi is None:
            raise SimulationError(f"{mpirun!r} not found on PATH; install an MPI (the liggghts "
                                  "package brings mpirun) or run with np=1")
        cmd = [mpi, "-np", str(np), *cmd]
    stdbuf = shutil.which("stdbuf")
    if stdbuf is not None:
        cmd = [stdbuf, "-o0", *cmd]
    return cmd


_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps")
_THERMO = re.compile(r"^\s*(\d+)\s+(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+\S+\s*$")


def parse_screen_line(line: str) -> tuple[str, list[str]] | None:
    """Classify one screen line: ``("marker", words)``, ``("thermo", fields)``,
    ``("error", [text])`` or None."""
    s = line.strip()
    if s.startswith("COLLISIO "):
        return "marker", s.split()[1:]
    if s.startswith("ERROR"):
        return "error", [s]
    m = _THERMO.match(s)
    if m:
        return "thermo", list(m.groups())
    return None


def is_finished(out_dir: str | os.PathLike[str]) -> bool:
    """True when ``out_dir`` holds a finished run (its ``run.json`` is written last)."""
    return (Path(out_dir) / SIDECAR_NAME).is_file()


def _process_cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of process ``pid`` so far (Linux ``/proc``), or None."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _estimate_total(p: SiloParams) -> int:
    return (len(p.batches) * p.fill_batch_steps + p.settle_chunk_steps + p.flow_steps
            + p.record_steps)


class _RunState:
    """What the screen output told us about the run."""

    def __init__(self, p: SiloParams) -> None:
        self.p = p
        self.stage = "setup"
        self.step = 0
        self.version = ""
        self.errors: list[str] = []
        self.warnings: list[str] = []
        self.markers: dict[str, list[str]] = {}
        self.n_inserted: list[int] = []
        self.total = _estimate_total(p)
        self.settle_steps = 0
        self.settle_failed: list[str] | None = None
        #: stage -> [LIGGGHTS loop seconds, steps], from the "Loop time of" lines
        self.loop_time: dict[str, list[float]] = {}
        self.cpu_seconds = 0.0
        #: pid whose CPU time is sampled at each stage change (serial runs only)
        self.pid: int | None = None
        self.stage_cpu: dict[str, float] = {}
        self._cpu_mark = 0.0

    def _charge_cpu(self) -> None:
        if self.pid is None:
            return
        now = _process_cpu_seconds(self.pid)
        if now is None:
            return
        self.stage_cpu[self.stage] = self.stage_cpu.get(self.stage, 0.0) + now - self._cpu_mark
        self._cpu_mark = now

    def feed(self, line: str) -> Progress | None:
        if not self.version and line.startswith("LIGGGHTS ("):
            self.version = line.strip()
        if "WARNING" in line and len(self.warnings) < 50:
            self.warnings.append(line.strip())
        m = _LOOP.match(line)
        if m:
            acc = self.loop_time.setdefault(self.stage, [0.0, 0])
            acc[0] += float(m.group(1))
            acc[1] += int(m.group(3))
            return None
        kind = parse_screen_line(line)
        if kind is None:
            return None
        what, words = kind
        if what == "error":
            self.errors.append(words[0])
            return None
        if what == "thermo":
            self.step = int(words[0])
            try:
                ke = float(words[4])
            except ValueError:
                ke = None
            return Progress(self.step, self.stage, self.total, ke)
        key = words[0]
        if key in ("STAGE", "DONE"):
            self._charge_cpu()
        if key == "STAGE":
            self.stage = words[1]
            if self.stage == "flow" and "SETTLED" in self.markers:
                settled = int(self.markers["SETTLED"][0])
                filled = int(self.markers["FILLED"][0])
                self.total += settled - filled - self.p.settle_chunk_steps
        elif key == "BATCH":
            self.n_inserted.append(int(words[4]))
        elif key == "SETTLE_FAILED":
            self.settle_failed = words[1:]
        elif key == "DONE":
            self.stage = "done"
        if key != "CLOG":
            self.markers[key] = words[1:]
        return Progress(self.step, self.stage, self.total)


def _clear_outputs(out: Path, files: DeckFiles) -> None:
    for name in _OUTPUTS:
        for cand in (out / name, out / (name + ".gz")):
            with contextlib.suppress(FileNotFoundError):
                cand.unlink()
    with contextlib.suppress(FileNotFoundError):
        (out / SIDECAR_NAME).unlink()


def _dump_frames(path: Path) -> Iterator[tuple[int, list[str]]]:
    """Yield ``(step, data lines)`` of a LAMMPS text dump (per-atom or local)."""
    with path.open() as fh:
        step = None
        lines: list[str] = []
        mode = ""
        for line in fh:
            if line.startswith("ITEM:"):
                if line.startswith("ITEM: TIMESTEP"):
                    if step is not None:
                        yield step, lines
                    step, lines, mode = None, [], "step"
                elif line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")):
                    mode = "data"
                else:
                    mode = "skip"
                continue
            if mode == "step":
                step = int(line)
                mode = "skip"
            elif mode == "data":
                lines.append(line)
        if step is not None:
            yield step, lines


def _filter_contacts(raw: Path, traj: Path, out: Path) -> dict[str, int]:
    """Keep the contact rows whose two grains both are in the trajectory frame of the step.

    Writes a LAMMPS local dump with the same header layout to ``out``.

    Returns
    -------
    dict
        ``frames``, ``rows_in`` and ``rows_out`` counts.
    """
    traj_frames = _dump_frames(traj)  # both dumps are in step order; contacts are a prefix
    rows_in = rows_out = frames = 0
    header_tail = ""
    with raw.open() as fh:
        for line in fh:
            if line.startswith("ITEM: BOX BOUNDS"):
                header_tail = line + "".join(next(fh) for _ in range(3))
                break
    cols = " ".join(CONTACT_COLUMNS)
    with out.open("w") as fo:
        for step, lines in _dump_frames(raw):
            keep_ids: set[str] = set()
            for tstep, tlines in traj_frames:
                if tstep == step:
                    keep_ids = {ln.split(" ", 1)[0] for ln in tlines}
                    break
                if tstep > step:  # pragma: no cover - LIGGGHTS dumps both every step
                    raise SimulationError(f"{raw}: contact frame {step} has no trajectory "
                                          "frame")
            kept = []
            for ln in lines:
                parts = ln.split()
                if parts[6] in keep_ids and parts[7] in keep_ids:
                    kept.append(ln)
            rows_in += len(lines)
            rows_out += len(kept)
            frames += 1
            fo.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{len(kept)}\n")
            fo.write(header_tail)
            fo.write(f"ITEM: ENTRIES {cols}\n")
            fo.writelines(kept)
    return {"frames": frames, "rows_in": rows_in, "rows_out": rows_out}


def _gzip(path: Path) -> Path:
    """Compress ``path`` to ``path.gz`` and remove the original.

    isal's igzip when available (several times faster than zlib); the header
    carries mtime 0, so the same dump always gives the same bytes.
    """
    target = path.with_name(path.name + ".gz")
    try:
        from isal.igzip import IGzipFile as _GzipFile  # type: ignore[import-not-found]
        level = 3
    except ImportError:  # pragma: no cover - isal is a dependency
        from gzip import GzipFile as _GzipFile  # type: ignore[assignment]
        level = 6
    with path.open("rb") as src, target.open("wb") as raw, \
            _GzipFile(filename=path.name, fileobj=raw, mode="wb", compresslevel=level,
                      mtime=0) as dst:
        shutil.copyfileobj(src, dst, 1 << 20)
    path.unlink()
    return target


def _read_clogs(path: Path) -> list[dict[str, Any]]:
    clogs: list[dict[str, Any]] = []
    if not path.is_file():
        return clogs
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        step, ke, n, zmin = line.split()[:4]
        clogs.append({"detected_step": int(step), "removed_step": int(step),
                      "n_moved": int(float(n)), "kinetic_energy": float(ke),
                      "z_lowest_in_outlet": float(zmin)})
    return clogs


def _stream(proc: subprocess.Popen[str], state: _RunState, screen: TextIO,
            progress: Callable[[Progress], None] | None) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        screen.write(line)
        rep = state.feed(line)
        if rep is not None and progress is not None:
            progress(rep)


def simulate(params: SiloParams, out_dir: str | os.PathLike[str], *, np: int = 1,
             progress: Callable[[Progress], None] | None = None, compress: bool = True,
             overwrite: bool = False, liggghts: str = "liggghts",
             mpirun: str = "mpirun") -> Path:
    """Run the bundled silo deck and write the run folder.

    Parameters
    ----------
    params : SiloParams
        Validated deck parameters.
    out_dir : path-like
        Run folder; created if needed.  ``screen.txt`` (LIGGGHTS's screen
        output) is kept only when the run fails.  It receives ``in.silo``, ``base.stl``,
        ``log.liggghts``, ``energy.txt``, ``clogs.txt``, the
        dumps (``traj.dump``, ``sparse.dump``, ``walls.dump``,
        ``contacts.dump``; ``.gz`` when ``compress``) and ``run.json``.
    np : int
        MPI ranks (1: serial, without mpirun).  Note that ``np > 1`` inserts a
        different packing than a serial run of the same seed.
    progress : callable, optional
        Called with a :class:`Progress` for every thermo line and stage marker.
    compress : bool
        gzip the dumps after the run (LIGGGHTS cannot write ``.gz`` itself).
    overwrite : bool
        Replace a finished run (one with ``run.json``) in ``out_dir``.
    liggghts, mpirun : str
        Executables.

    Returns
    -------
    Path
        The ``run.json`` written.

    Raises
    ------
    ParameterError
        Bad ``params``/``np``.
    SimulationError
        LIGGGHTS is missing or failed (the message carries its ``ERROR`` line),
        or the settle stage did not reach its kinetic-energy threshold.
    """
    if not isinstance(params, SiloParams):
        raise ParameterError(f"params must be a SiloParams, not {type(params).__name__}")
    files = DeckFiles()
    cmd = liggghts_command(np, liggghts=liggghts, mpirun=mpirun, deck=files.deck, log=files.log)
    out = Path(out_dir)
    if (out / SIDECAR_NAME).exists() and not overwrite:
        raise SimulationError(f"{out}: already holds a finished run ({SIDECAR_NAME}); choose "
                              "another folder or overwrite (--force)")
    out.mkdir(parents=True, exist_ok=True)
    _clear_outputs(out, files)
    (out / files.deck).write_text(render_deck(params, files))
    write_base_stl(params, out / files.base_stl)

    env = dict(os.environ)
    if np > 1 and hasattr(os, "geteuid") and os.geteuid() == 0:
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    state = _RunState(params)
    usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with (out / "screen.txt").open("w") as screen:
        try:
            proc = subprocess.Popen(cmd, cwd=out, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, encoding="utf-8",
                                    errors="replace", env=env, bufsize=1)
        except OSError as exc:
            raise SimulationError(f"cannot start LIGGGHTS ({' '.join(cmd)}): {exc}") from None
        if np == 1:
            state.pid = proc.pid  # stdbuf execs LIGGGHTS: the same process
        try:
            _stream(proc, state, screen, progress)
            rc = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            raise
    wall = time.perf_counter() - t0
    usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    state.cpu_seconds = (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)
    where = f"{out / files.log} and {out / 'screen.txt'}"
    if state.errors:
        raise SimulationError(f"LIGGGHTS failed: {state.errors[0]} (see {where})")
    if rc != 0:
        raise SimulationError(f"LIGGGHTS exited with code {rc} without an ERROR line "
                              f"(see {where})")
    if state.settle_failed is not None:
        raise SimulationError(
            f"the packing did not settle to Ek <= {params.settle_kinetic_energy:g} J within "
            f"settle_max_steps={params.settle_max_steps} (Ek = {state.settle_failed[1]} J at "
            f"step {state.settle_failed[0]}); raise settle_max_steps (see {where})")
    if "DONE" not in state.markers:
        raise SimulationError(f"LIGGGHTS stopped before the end of the deck (see {where})")
    (out / "screen.txt").unlink()  # a successful run's screen output is log.liggghts
    return _finish(params, out, files, state, cmd, np, wall, compress)


def _finish(p: SiloParams, out: Path, files: DeckFiles, state: _RunState, cmd: list[str],
            np: int, wall: float, compress: bool) -> Path:
    mk = state.markers
    n_final = int(mk["DONE"][1])
    n_filled = int(mk["FILLED"][1])
    if n_filled != p.n_total:
        # insert/pack could not place a batch: the run is real but not what was asked.
        msg = f"{out}: inserted {n_filled} grains, {p.n_total} requested"
        log.warning(msg)
        state.warnings.append("collisio: " + msg)
    if n_final != n_filled:
        raise SimulationError(f"{out}: grain number changed from {n_filled} to {n_final}; "
                              "the periodic re-introduction lost grains")
    rec_start, rec_end = int(mk["RECORD_START"][0]), int(mk["RECORD_END"][0])

    contacts_info: dict[str, Any] | None = None
    traj = out / files.trajectory
    if p.contacts:
        raw = out / files.contacts
        kept = raw.with_name("contacts.raw.dump")
        raw.rename(kept)
        counts = _filter_contacts(kept, traj, raw)
        kept.unlink()
        c_end = int(mk["CONTACTS_END"][0])
        contacts_info = {
            "files": [files.contacts], "interval": 1, "first_step": rec_start,
            "last_step": c_end, "columns": list(CONTACT_COLUMNS),
            "compute": "pair/gran/local id pos force delta contactPoint",
            "filter": "rows whose two grains are both in the trajectory frame of the same step",
            "rows_before_filter": counts["rows_in"], "rows": counts["rows_out"],
            "frames": counts["frames"],
        }

    names = {"trajectory": files.trajectory, "sparse": files.sparse, "walls": files.walls,
             "contacts": files.contacts}
    if compress:
        for key, name in list(names.items()):
            path = out / name
            if key == "contacts" and not p.contacts:
                continue
            names[key] = _gzip(path).name
        if contacts_info is not None:
            contacts_info["files"] = [names["contacts"]]

    open_step = int(mk["OPEN"][0])
    first_sparse = -(-open_step // p.sparse_every) * p.sparse_every
    last_sparse = rec_end // p.sparse_every * p.sparse_every
    fmt_pos = f"%.{p.position_digits}g"
    info: dict[str, Any] = {
        "sidecar_version": 1,
        "units": "SI",
        "geometry": {
            "silo_width": p.silo_width, "silo_height": p.silo_height, "depth": p.depth,
            "outlet_width": p.outlet_width, "outlet_center_x": p.outlet_center_x,
            "base_z": p.base_z, "removal_depth": p.removal_depth_d * p.diameter,
            "box": box_bounds(p), "periodic": [False, False, True],
            "vertical_axis": "z", "horizontal_axis": "x", "depth_axis": "y",
            "walls": {"x": [0.0, p.silo_width], "y": [0.0, p.depth]},
        },
        "material": {
            "diameter": p.diameter, "density": p.density, "youngs_modulus": p.youngs_modulus,
            "poisson_ratio": p.poisson_ratio, "restitution": p.restitution,
            "friction": p.friction, "wall_friction": p.friction,
            "contact_model": "hertz, tangential history (LIGGGHTS 3.8 pair gran)",
        },
        "dt": p.dt, "gravity": p.gravity,
        "n_particles": n_final,
        "dumps": {
            "trajectory": {"files": [names["trajectory"]], "interval": 1,
                           "first_step": rec_start, "last_step": rec_end,
                           "region": record_region(p), "format": fmt_pos,
                           "columns": list(TRAJ_COLUMNS), "sorted": "id"},
            "sparse": {"files": [names["sparse"]], "interval": p.sparse_every,
                       "first_step": first_sparse, "last_step": last_sparse, "region": None,
                       "format": fmt_pos, "columns": list(TRAJ_COLUMNS), "sorted": "id"},
            "contacts": contacts_info,
            "walls": {"files": [names["walls"]], "interval": p.sparse_every,
                      "first_step": first_sparse, "last_step": last_sparse,
                      "columns": list(WALL_COLUMNS), "units": "N",
                      "meaning": "f_force_wxlo / f_force_wxhi: force exerted BY the wall x = 0 "
                                 "/ x = W ON each grain (the grain pushes the wall with the "
                                 "opposite force)"},
            "energy": {"files": [files.energy], "interval": p.energy_every,
                       "columns": ["step", "natoms", "ke_translational", "ke_rotational",
                                   "n_below_base", "n_exited"], "units": "J",
                       "meaning": "n_below_base: grains below the base now; n_exited: "
                                  "cumulative grains that fell through the outlet and were "
                                  "re-introduced at the top (minus the sum of z image "
                                  "flags, exact)"},
        },
        "stages": {
            "fill_end_step": int(mk["FILLED"][0]), "settle_step": int(mk["SETTLED"][0]),
            "settle_kinetic_energy": float(mk["SETTLED"][1]),
            "open_step": open_step, "record_start_step": rec_start,
            "record_end_step": rec_end, "check_every": p.check_every,
            "fill_batches": p.batches, "grains_after_batch": state.n_inserted,
        },
        "clogs": _read_clogs(out / files.clogs),
        "clog_detection": {
            "kinetic_energy_threshold": p.clog_kinetic_energy,
            "kinetic_energy": "translational, all grains (rattlers spinning about y against "
                              "a front/back wall keep rotational Ek for seconds)",
            "removal": f"grains with |x - outlet_center_x| < D/2, z > base_z - 0.5 d and z < "
                       f"z_lowest_in_outlet + {p.arch_height_d:g} d are mirrored to "
                       "z' = base_z - d - (z - z_lowest_in_outlet) between detected_step and "
                       "detected_step + 1",
            "log": files.clogs,
        },
        "liggghts": {"version": state.version, "command": cmd, "input": files.deck,
                     "log": files.log, "np": np,
                     "warnings": state.warnings[:20]},
        "timing": {"wall_seconds": wall, "steps": rec_end,
                   "seconds_per_step": wall / max(rec_end, 1),
                   "cpu_seconds": state.cpu_seconds,
                   "cpu_seconds_per_step": state.cpu_seconds / max(rec_end, 1),
                   "load_average_1min": os.getloadavg()[0],
                   "stages": {k: {"loop_seconds": v[0], "steps": int(v[1]),
                                  "seconds_per_step": v[0] / max(v[1], 1),
                                  "cpu_seconds": state.stage_cpu.get(k),
                                  "cpu_seconds_per_step": (state.stage_cpu[k] / max(v[1], 1)
                                                           if k in state.stage_cpu else None)}
                              for k, v in state.loop_time.items()}},
        "parameters": p.to_dict(),
        "collisio_version": __version__,
    }
    return write_sidecar(info, out / SIDECAR_NAME)

