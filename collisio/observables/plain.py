"""The observables of one run as plain NumPy arrays, before they become an ``xarray.Dataset``.

:func:`collisio.observables.analyze_tables_plain` returns a :class:`PlainDataset`:
the variables as ``(dims, array, attrs)`` exactly as they are handed to
``xarray.Dataset``.  It converts to xarray (:meth:`PlainDataset.to_xarray`) and
writes the same netCDF4 file as ``to_xarray().to_netcdf(path, engine="netcdf4")``
(:meth:`PlainDataset.to_netcdf`) without importing xarray.  Importing xarray
also makes it probe dask and ``distributed``, seconds on a loaded machine;
skipping that is what keeps a re-run of ``collisio analyze`` short.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from numbers import Number
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["PlainDataset", "PlainVariable"]

#: Attrs a CF bounds variable drops when its parent has the same value (as xarray).
_BOUNDS_SHARED = ("units", "standard_name", "axis", "positive", "calendar", "long_name",
                  "leap_month", "leap_year", "month_lengths")


@dataclass(frozen=True)
class PlainVariable:
    """One variable: dimension names, values (shape matching ``dims``) and attrs."""

    dims: tuple[str, ...]
    values: np.ndarray
    attrs: dict[str, Any]


def _variable(item: tuple[tuple[str, ...], Any, dict[str, Any]]) -> PlainVariable:
    dims, data, attrs = item
    return PlainVariable(tuple(dims), np.asarray(data), dict(attrs))


def _check_attr(owner: str, key: str, value: Any) -> None:
    ok = isinstance(value, (str, bytes, Number, np.ndarray, np.number, list, tuple))
    if not ok or isinstance(value, bool):
        raise TypeError(f"attribute {key!r} of {owner} is a {type(value).__name__}: netCDF "
                        "attributes must be str, numbers, or lists/arrays of them")


def _set_attr(obj: Any, key: str, value: Any) -> None:
    # As xarray's netCDF4 backend: a list of strings is an NC_STRING array attribute.
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        obj.setncattr_string(key, list(value))
    else:
        obj.setncattr(key, value)


class PlainDataset:
    """Observables as ``name -> PlainVariable`` (data variables and coordinates) and attrs.

    Parameters
    ----------
    data_vars, coords : dict of str to tuple
        ``name -> (dims, values, attrs)``, as ``xarray.Dataset(data_vars, coords)`` takes them.
    attrs : dict
        Dataset attributes (str or numbers).

    Notes
    -----
    ``name in ds``, ``ds[name].values``, ``ds[name].dims``, ``ds[name].attrs`` and
    ``ds.attrs`` behave as on the ``xarray.Dataset`` that :meth:`to_xarray` builds,
    so :func:`collisio.observables.summary` takes either.
    """

    def __init__(self, data_vars: dict[str, Any], coords: dict[str, Any],
                 attrs: dict[str, Any]) -> None:
        self._data_items = dict(data_vars)
        self._coord_items = dict(coords)
        self.data_vars = {k: _variable(v) for k, v in self._data_items.items()}
        self.coords = {k: _variable(v) for k, v in self._coord_items.items()}
        self.attrs = dict(attrs)

    def __contains__(self, name: object) -> bool:
        return name in self.data_vars or name in self.coords

    def __getitem__(self, name: str) -> PlainVariable:
        if name in self.data_vars:
            return self.data_vars[name]
        return self.coords[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.data_vars)

    def to_xarray(self) -> xr.Dataset:
        """The ``xarray.Dataset`` (the same call :func:`analyze_tables` returns)."""
        import xarray as xr

        return xr.Dataset(data_vars=self._data_items, coords=self._coord_items,
                          attrs=self.attrs)

    def _encoded(self) -> tuple[dict[str, PlainVariable], dict[str, Any]]:
        """Variables in xarray's on-disk order with CF ``coordinates`` attrs, and global attrs.

        As ``xarray.conventions.encode_dataset_coordinates``: each data variable
        lists (sorted) the non-dimension coordinates whose dims are a subset of
        its own; those no data variable lists go into the global ``coordinates``;
        and as ``xarray.conventions.cf_encoder``, a bounds variable drops the
        attrs it shares with its parent.
        """
        non_dim = [k for k, v in self.coords.items() if v.dims != (k,)]
        out: dict[str, PlainVariable] = {}
        written: set[str] = set()
        for name, var in self.data_vars.items():
            attrs = dict(var.attrs)
            mine = sorted(c for c in non_dim if set(self.coords[c].dims) <= set(var.dims))
            if mine and "coordinates" not in attrs:
                attrs["coordinates"] = " ".join(mine)
            written.update(attrs.get("coordinates", "").split())
            out[name] = PlainVariable(var.dims, var.values, attrs)
        out.update(self.coords)
        # CF cell boundaries: a bounds variable does not repeat its parent's attrs
        # (xarray's cf_encoder, pydata/xarray#2921).
        for var in list(out.values()):
            bounds = var.attrs.get("bounds")
            if not bounds or bounds not in out:
                continue
            b = out[bounds]
            kept = {k: v for k, v in b.attrs.items()
                    if not (k in _BOUNDS_SHARED and k in var.attrs and var.attrs[k] == v)}
            out[bounds] = PlainVariable(b.dims, b.values, kept)
        attrs = dict(self.attrs)
        rest = sorted(set(non_dim) - written)
        if rest and "coordinates" not in attrs:
            attrs["coordinates"] = " ".join(rest)
        return out, attrs

    def to_netcdf(self, path: str | os.PathLike[str]) -> None:
        """Write a netCDF4 file equal to ``to_xarray().to_netcdf(path, engine="netcdf4")``.

        Same dimensions, variables (order, dtype, values), attributes, CF
        ``coordinates`` and ``_FillValue`` (NaN for floats, as xarray's default),
        uncompressed; ``xarray.open_dataset`` reads it back identical.

        Parameters
        ----------
        path : path-like
            The file to (over)write.

        Raises
        ------
        TypeError
            If an attribute cannot be stored in netCDF (as xarray refuses it).
        ValueError
            If a dimension has two lengths.
        """
        import netCDF4

        variables, attrs = self._encoded()
        sizes: dict[str, int] = {}
        for name, var in variables.items():
            if var.values.ndim != len(var.dims):
                raise ValueError(f"variable {name!r}: {var.values.ndim}-d values for dims "
                                 f"{var.dims}")
            for dim, n in zip(var.dims, var.values.shape, strict=True):
                if sizes.setdefault(dim, n) != n:
                    raise ValueError(f"dimension {dim!r} has lengths {sizes[dim]} and {n}")
            for key, value in var.attrs.items():
                _check_attr(f"variable {name!r}", key, value)
        for key, value in attrs.items():
            _check_attr("the dataset", key, value)
        with netCDF4.Dataset(os.fspath(path), mode="w", format="NETCDF4") as nc:
            for key, value in attrs.items():
                _set_attr(nc, key, value)
            for dim, n in sizes.items():
                nc.createDimension(dim, n)
            for name, var in variables.items():
                values = var.values
                if values.dtype.kind == "b":
                    raise TypeError(f"variable {name!r} is boolean: store it as int8")
                fill = values.dtype.type(np.nan) if values.dtype.kind == "f" else None
                ncvar = nc.createVariable(name, values.dtype, var.dims, fill_value=fill)
                for key, value in var.attrs.items():
                    _set_attr(ncvar, key, value)
                if values.size:
                    ncvar[...] = values
