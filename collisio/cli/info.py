"""``collisio info DUMPS...``: what is in a set of dump files, without analysing it.

Prints the files, frames, first and last step, the dump interval, the gaps
(step differences above the interval), the columns, the positions' precision
and the range of atom counts.  ``--json`` prints the same as one JSON object.
"""

from __future__ import annotations

import json
import os
from typing import Any

import click

__all__ = ["command", "describe_dumps"]

#: Gaps listed one by one in the output (all are counted).
MAX_LISTED_GAPS = 20


def describe_dumps(paths: list[str]) -> dict[str, Any]:
    """Describe dump files (one pass over headers; positions of the first frame only).

    Parameters
    ----------
    paths : list of str
        Files or globs, as :func:`collisio.readers.open_dump` takes them.

    Returns
    -------
    dict
        ``files``, ``total_bytes``, ``n_frames``, ``first_step``, ``last_step``,
        ``step_interval``, ``n_gaps``, ``missing_frames``, ``gaps`` (up to
        :data:`MAX_LISTED_GAPS` of ``{"after_step", "next_step"}``), ``columns``,
        ``precision`` (significant digits of positions), ``natoms_min``,
        ``natoms_max``, ``spacing`` (``"single"``, ``"regular"`` or ``"log"``:
        log-spaced steps have no gaps) and ``units`` (the LAMMPS style of
        ``ITEM: UNITS``, or None).
    """
    import numpy as np

    from collisio.readers import open_dump
    from collisio.readers.steps import step_spacing

    traj = open_dump(paths)
    steps = np.asarray(traj.steps, dtype=np.int64)
    natoms = np.asarray(traj.natoms, dtype=np.int64)
    spacing = step_spacing(steps)
    interval = spacing.interval
    gaps: list[dict[str, int]] = []
    n_gaps = missing = 0
    if interval and spacing.kind == "regular":
        diffs = np.diff(steps)
        where = np.flatnonzero(diffs > interval)
        n_gaps = int(where.size)
        missing = int(np.sum(np.ceil(diffs[where] / interval) - 1)) if n_gaps else 0
        gaps = [{"after_step": int(steps[k]), "next_step": int(steps[k + 1])}
                for k in where[:MAX_LISTED_GAPS]]
    return {
        "files": list(traj.files),
        "total_bytes": int(sum(os.path.getsize(f) for f in traj.files)),
        "n_frames": int(len(traj)),
        "first_step": int(steps[0]) if steps.size else None,
        "last_step": int(steps[-1]) if steps.size else None,
        "step_interval": interval,
        "n_gaps": n_gaps,
        "missing_frames": missing,
        "gaps": gaps,
        "columns": list(traj.columns),
        "precision": traj.precision if steps.size else None,
        "natoms_min": int(natoms.min()) if natoms.size else None,
        "natoms_max": int(natoms.max()) if natoms.size else None,
        "spacing": spacing.kind,
        "units": traj.units,
    }


def _text(info: dict[str, Any]) -> str:
    nf = len(info["files"])
    prec = info["precision"]
    prec_text = "unknown" if prec is None else f"{prec} significant digits"
    if prec is not None and prec < 10:
        prec_text += " (below 10: contacts flip between frames; counts need correcting)"
    lines = [
        f"files        {nf} ({info['total_bytes'] / 1e6:.3f} MB)"
        + (f": {info['files'][0]}" if nf == 1 else f": {info['files'][0]} .. {info['files'][-1]}"),
        f"frames       {info['n_frames']}",
        f"steps        {info['first_step']} .. {info['last_step']}",
        f"interval     {info['step_interval']} steps"
        + (" (log-spaced: the interval grows by decades)" if info.get("spacing") == "log" else ""),
        f"gaps         {info['n_gaps']} ({info['missing_frames']} frames missing)",
    ]
    for g in info["gaps"]:
        lines.append(f"               {g['after_step']} -> {g['next_step']}")
    if info["n_gaps"] > len(info["gaps"]):
        lines.append(f"               ... and {info['n_gaps'] - len(info['gaps'])} more")
    lines += [
        f"columns      {' '.join(info['columns'])}",
        f"precision    {prec_text}",
        f"atoms        {info['natoms_min']} .. {info['natoms_max']} per frame",
        f"units        {info.get('units') or 'not in the dump (taken as SI)'}",
    ]
    return "\n".join(lines)


@click.command("info", short_help="Describe dump files: frames, steps, columns, precision.")
@click.argument("dumps", nargs=-1, required=True, metavar="DUMPS... | RUN_DIR")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object.")
def command(dumps: tuple[str, ...], json_output: bool) -> None:
    """Describe the dump files DUMPS (files or globs, plain or compressed), or the
    trajectory of the run folder RUN_DIR (with its sidecar and log)."""
    from collisio.readers.log import find_log
    from collisio.sidecar import find_sidecar
    from collisio.workflows.parameters import resolve_dumps

    paths = resolve_dumps(list(dumps))
    info = describe_dumps(paths)
    side, run_log = find_sidecar(paths), find_log(paths)
    info["sidecar"] = None if side is None else str(side)
    info["log"] = None if run_log is None else str(run_log)
    if json_output:
        click.echo(json.dumps(info))
        return
    text = _text(info)
    text += f"\nsidecar      {info['sidecar'] or 'none'}\nlog          {info['log'] or 'none'}"
    click.echo(text)
