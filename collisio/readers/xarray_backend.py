"""xarray backend ``engine="liggghts"``: a dump as an :class:`xarray.Dataset`.

::

    ds = xr.open_dataset("dump.liggghts", engine="liggghts")

Layout (changing particle counts included):

- dimensions ``step`` (the frames, in timestep order), ``id`` (the *union* of the
  particle ids of all frames, sorted) and ``axis`` (``x y z``);
- every dumped column is a ``(step, id)`` variable: float64 with NaN where a
  particle is absent from a frame; integer columns (``type``...) are int64 with
  ``-1`` there (attribute ``missing_value = -1``);
- ``present`` ``(step, id)`` bool says which particles each frame has;
- ``box_lo``/``box_hi`` ``(step, axis)`` (m) and ``periodic`` ``(axis)``; ``tilt``
  ``(step, 3)`` when the box is triclinic;
- ``attrs``: ``precision`` (significant digits of the positions),
  ``step_interval``, ``source_files``.

Units are those of LIGGGHTS ``units si`` (``units`` attributes: m, m/s, N,
rad/s, kg).  The dataset is loaded eagerly (a dump's frames have no common
shape until the id union is known): for dumps larger than memory, stream with
:func:`collisio.readers.open_dump`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import numpy as np
import xarray as xr
from xarray.backends import BackendEntrypoint

from collisio.readers._io import FRAME_STARTS, open_bytes

__all__ = ["LiggghtsBackendEntrypoint", "dump_to_dataset"]

_UNITS = {
    **dict.fromkeys(
        "x y z xu yu zu radius diameter cp_x cp_y cp_z x_i y_i z_i x_j y_j z_j".split(), "m"
    ),
    **dict.fromkeys("xs ys zs xsu ysu zsu".split(), "1"),
    **dict.fromkeys("vx vy vz".split(), "m/s"),
    **dict.fromkeys("fx fy fz".split(), "N"),
    **dict.fromkeys("omegax omegay omegaz".split(), "rad/s"),
    **dict.fromkeys("tqx tqy tqz".split(), "N m"),
    "mass": "kg",
    "density": "kg/m^3",
}
_LONG = {
    "x": "position x",
    "y": "position y",
    "z": "position z",
    "vx": "velocity x",
    "vy": "velocity y",
    "vz": "velocity z",
    "fx": "force x",
    "fy": "force y",
    "fz": "force z",
    "radius": "particle radius",
    "type": "particle type",
}


def dump_to_dataset(paths, drop_variables: Iterable[str] | None = None) -> xr.Dataset:
    """Read dump file(s) into the :class:`xarray.Dataset` described in the module docstring."""
    from collisio.readers.dump import open_dump

    traj = open_dump(paths)
    frames = list(traj)
    drop = set(drop_variables or ())
    steps = np.array([f.step for f in frames], dtype=np.int64)
    ids = np.unique(np.concatenate([f.ids for f in frames])) if frames else np.array([], int)
    nstep, nid = steps.size, ids.size
    names = [c for c in dict.fromkeys(c for f in frames for c in f.columns) if c != "id"]
    present = np.zeros((nstep, nid), dtype=bool)
    where = [np.searchsorted(ids, f.ids) for f in frames]
    for k, w in enumerate(where):
        present[k, w] = True
    data_vars: dict[str, tuple] = {}
    for name in names:
        if name in drop:
            continue
        is_int = any(name in f.columns and f.columns[name].dtype.kind in "iu" for f in frames)
        arr = np.full((nstep, nid), -1 if is_int else np.nan, dtype=np.int64 if is_int else float)
        for k, (f, w) in enumerate(zip(frames, where, strict=True)):
            if name in f.columns:
                arr[k, w] = f.columns[name]
        attrs = {"long_name": _LONG.get(name, name)}
        if name in _UNITS:
            attrs["units"] = _UNITS[name]
        if is_int:
            attrs["missing_value"] = -1
        data_vars[name] = (("step", "id"), arr, attrs)
    data_vars["present"] = (
        ("step", "id"),
        present,
        {"long_name": "particle is in the frame"},
    )
    if frames:
        box = np.stack([f.box for f in frames])
        data_vars["box_lo"] = (("step", "axis"), box[:, :, 0], {"units": "m"})
        data_vars["box_hi"] = (("step", "axis"), box[:, :, 1], {"units": "m"})
        data_vars["periodic"] = (("axis",), np.array(frames[0].periodic))
        if frames[0].tilt is not None:
            tilt = np.stack([f.tilt for f in frames])
            data_vars["tilt"] = (("step", "tilt_factor"), tilt, {"units": "m"})
    coords = {"step": steps, "id": ids, "axis": ["x", "y", "z"]}
    if frames and frames[0].tilt is not None:
        coords["tilt_factor"] = ["xy", "xz", "yz"]
    attrs = {
        "precision": -1 if not frames or frames[0].precision is None else frames[0].precision,
        "step_interval": -1 if traj.step_interval is None else traj.step_interval,
        "source_files": list(traj.files),
        "conventions": "collisio LIGGGHTS dump; units si; see collisio.readers.xarray_backend",
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


class LiggghtsBackendEntrypoint(BackendEntrypoint):
    """``xr.open_dataset(path, engine="liggghts")`` for LIGGGHTS/LAMMPS text dumps."""

    description = "LIGGGHTS/LAMMPS dump custom text files (plain, gz, bz2, xz) via collisio"
    url = "https://github.com/collisio/collisio"
    open_dataset_parameters = ("filename_or_obj", "drop_variables")

    def open_dataset(self, filename_or_obj, *, drop_variables=None) -> xr.Dataset:  # type: ignore[override]
        """Read the dump eagerly (see the module docstring for the layout)."""
        return dump_to_dataset(os.fspath(filename_or_obj), drop_variables=drop_variables)

    def guess_can_open(self, filename_or_obj) -> bool:
        """True for a file that starts with ``ITEM: TIMESTEP`` (after decompression), or
        with the ``ITEM: UNITS``/``ITEM: TIME`` LAMMPS writes before it."""
        try:
            path = os.fspath(filename_or_obj)
        except TypeError:
            return False
        if not os.path.isfile(path):
            return False
        try:
            with open_bytes(path) as f:
                head = f.read(64)
        except OSError:
            return False
        return head.lstrip().startswith(FRAME_STARTS)
