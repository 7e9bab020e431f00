"""The append-only, resumable, crash-safe event store.

Layout of a store folder::

    manifest.json        attrs + the list of committed segments (the commit point)
    seg-000000.nc        immutable netCDF4 segments, one per commit
    seg-000001.nc        (groups: one per table, plus "checkpoint")
    lock                 fcntl lock held by the one writer

A commit writes the segment to a temporary file, fsyncs it, renames it into
place, then does the same for the manifest.  The manifest rename is the commit
point: a segment that the manifest does not list (a crash between the two
renames) is an orphan, deleted when the store is next opened for writing and
rewritten identically by the resumed run.  Each segment's ``checkpoint`` group
holds the extractor state after its last frame, so the last listed segment is
always enough to continue.

Only one writer at a time: opening with ``mode="a"`` takes an exclusive
``fcntl.flock`` on ``lock`` and a second writer gets :class:`StoreError`.
Readers (``mode="r"``) take no lock; they see the manifest as of ``open``.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from collisio.atomic import atomic_path, write_bytes
from collisio.errors import StoreError
from collisio.schema import FLOW_KINDS, FLOW_SOURCES, TABLES

__all__ = ["MANIFEST", "STORE_VERSION", "EventStore"]

MANIFEST = "manifest.json"
STORE_VERSION = 1
_LOCK = "lock"
#: attrs that may change when a store is resumed (the inputs grow).
_MUTABLE_ATTRS = frozenset({"inputs", "collisio_version"})


#: The separators of the manifest (compact: the C encoder, no indent).
_COMPACT = (",", ":")
#: ``json.dumps``'s own separators (no indent), those of :meth:`EventStore.fingerprint`.
_DEFAULT = (", ", ": ")


def _dumps_sorted(obj: dict[str, Any], separators: tuple[str, str],
                  encoded: dict[str, str]) -> str:
    """``json.dumps(obj, sort_keys=True, separators=separators)`` (str keys), except that
    the values of the keys in `encoded` are taken as given there (their encodings with
    the same options): the same text, without encoding those values again."""
    item, key = separators
    return "{" + item.join(
        json.dumps(k) + key + (encoded[k] if k in encoded else
                               json.dumps(obj[k], sort_keys=True, separators=separators))
        for k in sorted(obj)) + "}"


def _load_consolidated(path: Path, key: str, selection: dict[str, tuple[str, ...]]
                       ) -> dict[str, dict[str, np.ndarray]] | None:
    """The columns ``selection`` (table -> columns) of a consolidated ``.npz`` written with
    ``key``, else None."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            if str(npz["key"]) != key:
                return None
            return {name: {c: npz[f"{name}.{c}"] for c in cols}
                    for name, cols in selection.items()}
    except (OSError, ValueError, KeyError, EOFError):  # missing, truncated, other schema
        return None


def _save_consolidated(path: Path, key: str, cols: dict[str, dict[str, np.ndarray]]) -> None:
    """Write every table's columns and ``key`` to ``path`` atomically (skipped on OSError)."""
    with contextlib.suppress(OSError), atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, key=np.array(key),
                 **{f"{name}.{c}": a for name, table in cols.items() for c, a in table.items()})


class EventStore:
    """A folder of event tables; open it with :meth:`open`.

    Attributes
    ----------
    path : Path
        The store folder.
    mode : str
        ``"r"`` or ``"a"``.
    """

    def __init__(self, path: Path, mode: str, manifest: dict[str, Any],
                 lock_fd: int | None) -> None:
        self.path = path
        self.mode = mode
        self._manifest = manifest
        self._lock_fd = lock_fd
        # the JSON of the manifest's attrs by separators, for the attrs object it holds:
        # encoded once, not at every commit (the inputs of a series: a record a file)
        self._attrs_json: tuple[Any, dict[tuple[str, str], str]] = (None, {})

    # ------------------------------------------------------------ open/close
    @classmethod
    def open(cls, path: str | os.PathLike[str], mode: str = "r") -> EventStore:
        """Open a store.

        Parameters
        ----------
        path : path-like
            The store folder (created by ``mode="a"`` when missing).
        mode : {"r", "a"}
            Read only, or append (exclusive writer).

        Raises
        ------
        StoreError
            When the folder is not a store (``"r"``), is locked by another
            writer (``"a"``), or its manifest is unreadable.
        """
        p = Path(path)
        if mode not in ("r", "a"):
            raise StoreError(f"{p}: mode must be 'r' or 'a', got {mode!r}")
        if mode == "r":
            if not (p / MANIFEST).is_file():
                raise StoreError(
                    f"{p}: not an event store (no {MANIFEST}); run `collisio analyze` first")
            return cls(p, mode, cls._read_manifest(p), None)
        if p.exists() and not p.is_dir():
            raise StoreError(f"{p}: exists and is not a folder; choose another store path")
        if p.is_dir() and not (p / MANIFEST).exists() and any(
                not f.name.startswith(".") and f.name != _LOCK for f in p.iterdir()):
            raise StoreError(f"{p}: folder is not empty and is not an event store; "
                             "choose an empty or new folder")
        p.mkdir(parents=True, exist_ok=True)
        fd = os.open(p / _LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise StoreError(
                f"{p}: the store is being written by another process (pid {holder}); wait for it "
                "to finish, or write to another store") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        try:
            manifest = (cls._read_manifest(p) if (p / MANIFEST).exists()
                        else {"store_version": STORE_VERSION, "attrs": None, "segments": []})
            store = cls(p, mode, manifest, fd)
            store._remove_orphans()
        except BaseException:
            os.close(fd)
            raise
        return store

    @staticmethod
    def _read_manifest(p: Path) -> dict[str, Any]:
        try:
            m = json.loads((p / MANIFEST).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise StoreError(f"{p / MANIFEST}: unreadable manifest ({exc}); delete the store "
                             "and analyze again") from None
        if m.get("store_version", 0) > STORE_VERSION:
            raise StoreError(f"{p}: store_version {m['store_version']} is newer than this "
                             f"collisio understands ({STORE_VERSION}); upgrade collisio")
        return m

    def _remove_orphans(self) -> None:
        listed = {s["file"] for s in self._manifest["segments"]}
        for f in self.path.iterdir():
            if f.name.startswith(".") and ".tmp-" in f.name:
                f.unlink(missing_ok=True)
            elif f.name.startswith("seg-") and f.name not in listed:
                f.unlink(missing_ok=True)

    def close(self) -> None:
        """Release the writer lock (if any)."""
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> EventStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------- reading
    @property
    def attrs(self) -> dict[str, Any]:
        """Store attributes (dt, dump_interval, precision, correction, geometry, ...).

        ``first_step``, ``last_step`` and ``n_frames`` cover the committed frames.
        """
        a = dict(self._manifest.get("attrs") or {})
        segs = self._manifest["segments"]
        a["n_frames"] = int(sum(s["n_frames"] for s in segs))
        a["first_step"] = segs[0]["first_step"] if segs else None
        a["last_step"] = segs[-1]["last_step"] if segs else None
        a["n_segments"] = len(segs)
        return a

    @property
    def segments(self) -> list[dict[str, Any]]:
        """The committed segments (file, first/last step, frame and row counts)."""
        return [dict(s) for s in self._manifest["segments"]]

    @property
    def is_empty(self) -> bool:
        """True when nothing has been committed."""
        return not self._manifest["segments"]

    def _selection(self, names: tuple[str, ...], columns: dict[str, Any] | None
                   ) -> dict[str, tuple[str, ...]]:
        """table -> the columns to read (all of the schema's unless ``columns`` names some)."""
        columns = dict(columns or {})
        for name in (*names, *columns):
            if name not in TABLES:
                raise StoreError(f"{self.path}: no table {name!r}; tables are "
                                 f"{', '.join(TABLES)}")
        out = {}
        for name in names:
            schema = [c for c, *_ in TABLES[name]]
            wanted = columns.get(name)
            if wanted is None:
                out[name] = tuple(schema)
                continue
            unknown = sorted(set(wanted) - set(schema))
            if unknown:
                raise StoreError(f"{self.path}: table {name!r} has no column(s) {unknown}; "
                                 f"its columns are {', '.join(schema)}")
            out[name] = tuple(c for c in schema if c in set(wanted))
        return out

    def _segment_columns(self, selection: dict[str, tuple[str, ...]]
                         ) -> Iterator[dict[str, dict[str, np.ndarray]]]:
        """The columns ``selection`` (table -> columns) of each segment in commit order,
        one segment file open at a time (tables without rows there are left out)."""
        import netCDF4

        for seg in self._manifest["segments"]:
            wanted = [name for name in selection if seg["rows"].get(name)]
            if not wanted:
                continue
            f = self.path / seg["file"]
            out: dict[str, dict[str, np.ndarray]] = {}
            try:
                with netCDF4.Dataset(f, "r") as ds:
                    for name in wanted:
                        g = ds.groups[name]
                        cols = out[name] = {}
                        for c in selection[name]:
                            v = g.variables[c]
                            v.set_auto_mask(False)
                            cols[c] = np.asarray(v[:])
                        del cols
            except (OSError, KeyError) as exc:
                raise StoreError(f"{f}: segment listed in the manifest is missing or corrupt "
                                 f"({exc}); delete the store and analyze again") from None
            yield out
            del out  # nothing of this segment stays referenced while the next is read

    def _read_segments(self, selection: dict[str, tuple[str, ...]]
                       ) -> dict[str, dict[str, np.ndarray]]:
        """The columns ``selection`` (table -> columns) from the segments, opening each
        segment file once."""
        dtypes = {name: {c: dt for c, dt, *_ in TABLES[name]} for name in selection}
        parts: dict[str, dict[str, list[np.ndarray]]] = {
            name: {c: [] for c in cols} for name, cols in selection.items()}
        for seg in self._segment_columns(selection):
            for name, cols in seg.items():
                for c, a in cols.items():
                    parts[name][c].append(a)
        return {name: {c: (np.concatenate(v) if v else np.empty(0, dtype=dtypes[name][c]))
                       for c, v in cols.items()}
                for name, cols in parts.items()}

    def iter_segments(self, *names: str, columns: dict[str, Any] | None = None
                      ) -> Iterator[dict[str, Any]]:
        """The tables segment by segment, in commit order: one segment in memory at a time.

        Concatenating the yielded tables gives :meth:`tables` (same rows, same
        order), so a projection can reduce the big tables as it goes, its
        memory bounded by one segment instead of growing with the run.

        Parameters
        ----------
        *names : str
            Table names (of the schema).
        columns : dict of str to sequence of str, optional
            table -> the columns to read, as in :meth:`tables`.

        Yields
        ------
        dict of str to pandas.DataFrame
            Each of ``names`` with the segment's rows (an empty table where it has none).
        """
        yield from self._segments_as(self._frame, names, columns)

    def iter_segment_arrays(self, *names: str, columns: dict[str, Any] | None = None
                            ) -> Iterator[dict[str, dict[str, np.ndarray]]]:
        """:meth:`iter_segments` as numpy columns: the same rows, without pandas.

        Parameters
        ----------
        *names : str
            Table names (of the schema).
        columns : dict of str to sequence of str, optional
            table -> the columns to read, as in :meth:`tables`.

        Yields
        ------
        dict of str to dict of str to ndarray
            Each of ``names`` with the segment's rows as ``column -> (n,) array``
            (the schema's dtypes; empty arrays where the segment has none), the
            columns of :meth:`iter_segments`'s tables (see :meth:`arrays`).
        """
        yield from self._segments_as(self._named, names, columns)

    def _segments_as(self, make: Any, names: tuple[str, ...], columns: dict[str, Any] | None
                     ) -> Iterator[dict[str, Any]]:
        """The selected tables segment by segment, each made by ``make(name, columns)``."""
        selection = self._selection(names, columns)
        dtypes = {name: {c: dt for c, dt, *_ in TABLES[name]} for name in selection}
        for seg in self._segment_columns(selection):
            out = {name: make(name, seg.pop(name, None) or {
                c: np.empty(0, dtype=dtypes[name][c]) for c in cols})
                for name, cols in selection.items()}
            del seg  # the arrays now live in the tables only
            yield out
            del out

    def fingerprint(self) -> str:
        """What the committed tables depend on, as a JSON string.

        The store version, attrs and committed segments (file, steps, frame and
        row counts, and each segment file's size and mtime): two stores, or one
        store at two moments, with the same fingerprint hold the same tables.

        Raises
        ------
        StoreError
            When a segment listed in the manifest is missing.
        """
        segs = []
        for seg in self._manifest["segments"]:
            f = self.path / seg["file"]
            try:
                st = os.stat(f)
            except OSError as exc:
                raise StoreError(f"{f}: segment listed in the manifest is missing ({exc}); "
                                 "delete the store and analyze again") from None
            segs.append({**seg, "size": st.st_size, "mtime_ns": st.st_mtime_ns})
        attrs = self._manifest.get("attrs")
        return _dumps_sorted({"path": str(self.path.resolve()),
                              "store_version": self._manifest.get("store_version"),
                              "attrs": attrs, "segments": segs},
                             _DEFAULT, {"attrs": self._encoded_attrs(attrs, _DEFAULT)})

    def _columns(self, names: tuple[str, ...],
                 cache: str | os.PathLike[str] | None = None,
                 columns: dict[str, Any] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """Columns of several tables, from ``cache`` when it is of this very store state.

        Without ``cache``, each segment file is opened once.  With it, an
        ``.npz`` file holding the columns asked for and :meth:`fingerprint`:
        read when the fingerprint matches and it holds them, else (missing,
        stale, unreadable, or made for other columns) rebuilt from the segments
        with these columns only (no second copy of what is not read this way).
        A cache that cannot be written is skipped.
        """
        selection = self._selection(names, columns)
        if cache is None:
            return self._read_segments(selection)
        cache = Path(cache)
        key = self.fingerprint()
        cols = _load_consolidated(cache, key, selection)
        if cols is None:
            cols = self._read_segments(selection)
            _save_consolidated(cache, key, cols)
        return cols

    def tables(self, *names: str, cache: str | os.PathLike[str] | None = None,
               columns: dict[str, Any] | None = None) -> dict[str, Any]:
        """Several tables as :class:`pandas.DataFrame` s, reading each segment once.

        Equivalent to ``{name: self.table(name) for name in names}``.

        Parameters
        ----------
        *names : str
            Table names (of :data:`collisio.schema.TABLES`).
        cache : path-like, optional
            A consolidated copy of these tables (``.npz``, outside the store
            folder, e.g. ``OUT/tables.npz``), keyed on :meth:`fingerprint`.  It
            is read instead of the segments while the store is unchanged and
            (re)written otherwise: a re-run reads one file, not every segment.
            The values are the same either way.
        columns : dict of str to sequence of str, optional
            table -> the columns to read (in schema order); tables not named are
            read whole.  ``flow`` needs ``kind`` and ``source`` for their names.

        Raises
        ------
        StoreError
            For an unknown table or column.
        """
        return {name: self._frame(name, cols)
                for name, cols in self._columns(names, cache, columns).items()}

    def arrays(self, *names: str, cache: str | os.PathLike[str] | None = None,
               columns: dict[str, Any] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """Several tables as numpy columns: :meth:`tables` without pandas.

        The projection of ``collisio analyze`` reads the store this way, so that
        it never imports pandas; the values are those of :meth:`tables`.

        Parameters
        ----------
        *names : str
            Table names (of :data:`collisio.schema.TABLES`).
        cache, columns
            As in :meth:`tables` (the same cache file serves both).

        Returns
        -------
        dict of str to dict of str to ndarray
            table -> column -> (n,) array, in schema order and dtypes, except
            ``flow.kind`` and ``flow.source``: their names, as object arrays of
            str (the values of :meth:`tables`'s columns).

        Raises
        ------
        StoreError
            For an unknown table or column.
        """
        return {name: self._named(name, cols)
                for name, cols in self._columns(names, cache, columns).items()}

    def table(self, name: str):
        """One table as a :class:`pandas.DataFrame` (columns and units as in the schema).

        ``flow.kind`` and ``flow.source`` are returned as strings.
        """
        return self._frame(name, self._columns((name,))[name])

    @staticmethod
    def _named(name: str, cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``cols`` with ``flow.kind`` and ``flow.source`` as their names (object arrays)."""
        if name == "flow" and {"kind", "source"} <= set(cols):
            cols = dict(cols)
            cols["kind"] = np.asarray(FLOW_KINDS, dtype=object)[cols["kind"].astype(np.int64)]
            cols["source"] = np.asarray(FLOW_SOURCES, dtype=object)[
                cols["source"].astype(np.int64)]
        return cols

    @staticmethod
    def _frame(name: str, cols: dict[str, np.ndarray]):
        import pandas as pd

        df = pd.DataFrame(cols)
        if name == "flow" and {"kind", "source"} <= set(cols):
            df["kind"] = np.asarray(FLOW_KINDS, dtype=object)[cols["kind"].astype(np.int64)]
            df["source"] = np.asarray(FLOW_SOURCES, dtype=object)[
                cols["source"].astype(np.int64)]
        df.attrs["units"] = {c: u for c, _, u, _ in TABLES[name] if c in cols}
        return df

    def to_xarray(self):
        """All tables in one :class:`xarray.Dataset`.

        Each table is a dimension of the same name; its columns are variables
        ``<table>_<column>`` carrying ``units`` and ``long_name``.  The store's
        attrs are the dataset attrs (nested dicts as JSON strings).
        """
        import xarray as xr

        data = {}
        columns = self._columns(tuple(TABLES))
        for name, schema in TABLES.items():
            cols = columns[name]
            for c, _, units, long_name in schema:
                data[f"{name}_{c}"] = xr.Variable(
                    (name,), cols[c], attrs={"units": units, "long_name": long_name})
        attrs = {k: (json.dumps(v) if isinstance(v, dict | list) else v)
                 for k, v in self.attrs.items() if v is not None}
        return xr.Dataset(data, attrs=attrs)

    def checkpoint(self) -> dict[str, Any] | None:
        """The extractor state after the last committed frame, or None when empty."""
        import netCDF4

        if not self._manifest["segments"]:
            return None
        f = self.path / self._manifest["segments"][-1]["file"]
        try:
            with netCDF4.Dataset(f, "r") as ds:
                g = ds.groups["checkpoint"]
                state: dict[str, Any] = json.loads(g.getncattr("scalars"))
                for k, v in g.variables.items():
                    v.set_auto_mask(False)
                    state[k] = np.asarray(v[:])
        except (OSError, KeyError) as exc:
            raise StoreError(f"{f}: checkpoint unreadable ({exc}); delete the store and "
                             "analyze again") from None
        return state

    # ---------------------------------------------------------------- writing
    def _need_writer(self) -> None:
        if self.mode != "a" or self._lock_fd is None:
            raise StoreError(f"{self.path}: store is open read-only; open it with mode='a'")

    def set_attrs(self, attrs: dict[str, Any]) -> None:
        """Record the attrs of an empty store (written with the first commit).

        Raises
        ------
        StoreError
            If the store already holds segments with different attrs.
        """
        self._need_writer()
        clean = json.loads(json.dumps(attrs))
        old = self._manifest.get("attrs") or {}
        if self._manifest["segments"]:
            diff = sorted(k for k in set(old) | set(clean)
                          if k not in _MUTABLE_ATTRS and old.get(k) != clean.get(k))
            if diff:
                raise StoreError(
                    f"{self.path}: store was built with other parameters ({', '.join(diff)} "
                    "differ); analyze into a new store, or rebuild this one")
        self._manifest["attrs"] = clean
        if self._manifest["segments"]:
            self._write_manifest(self._manifest)

    def _encoded_attrs(self, attrs: Any, separators: tuple[str, str]) -> str:
        """``json.dumps(attrs, sort_keys=True, separators=separators)`` of the manifest's
        attrs object, encoded once per object and separators (:meth:`set_attrs` and
        :meth:`clear` replace the object; nothing changes it in place)."""
        held, texts = self._attrs_json
        if held is not attrs:
            held, texts = attrs, {}
            self._attrs_json = (held, texts)
        text = texts.get(separators)
        if text is None:
            text = texts[separators] = json.dumps(attrs, sort_keys=True, separators=separators)
        return text

    def _write_manifest(self, manifest: dict[str, Any]) -> None:
        # compact: the C encoder (indent= takes the pure-Python one, 0.1 s a commit for a
        # store of 1500 one-frame input files); the attrs are encoded once, not per commit
        text = _dumps_sorted(manifest, _COMPACT,
                             {"attrs": self._encoded_attrs(manifest.get("attrs"), _COMPACT)})
        write_bytes(self.path / MANIFEST, (text + "\n").encode())
        self._manifest = manifest

    def commit(self, tables: dict[str, dict[str, np.ndarray]], checkpoint: dict[str, Any],
               *, first_step: int, last_step: int, n_frames: int) -> None:
        """Append one immutable segment and move the manifest to it (atomically).

        Parameters
        ----------
        tables : dict
            table name -> column name -> 1-D array (the schema's columns).
        checkpoint : dict
            Extractor state after ``last_step``: ndarrays and JSON scalars.
        first_step, last_step : int
            Steps of the segment's first and last frame.
        n_frames : int
            Frames in the segment.
        """
        import netCDF4

        self._need_writer()
        if self._manifest.get("attrs") is None:
            raise StoreError(f"{self.path}: set_attrs() must come before the first commit")
        k = len(self._manifest["segments"])
        name = f"seg-{k:06d}.nc"
        final = self.path / name
        rows = {}
        with atomic_path(final, durable=True) as tmp:
            with netCDF4.Dataset(tmp, "w", format="NETCDF4") as ds:
                ds.setncattr("segment", k)
                ds.setncattr("first_step", int(first_step))
                ds.setncattr("last_step", int(last_step))
                for tname, schema in TABLES.items():
                    cols = tables.get(tname, {})
                    n = int(len(cols[schema[0][0]])) if cols else 0
                    rows[tname] = n
                    g = ds.createGroup(tname)
                    g.createDimension("row", n if n else None)
                    for c, dt, units, long_name in schema:
                        v = g.createVariable(c, dt, ("row",), fill_value=False)
                        v.setncattr("units", units)
                        v.setncattr("long_name", long_name)
                        if n:
                            a = np.asarray(cols[c], dtype=dt)
                            if a.shape != (n,):
                                raise StoreError(f"table {tname}: column {c} has "
                                                 f"{a.shape[0]} rows, expected {n}")
                            v[:] = a
                g = ds.createGroup("checkpoint")
                scalars = {}
                for key, val in checkpoint.items():
                    if isinstance(val, np.ndarray):
                        g.createDimension(key, val.shape[0] if val.shape[0] else None)
                        v = g.createVariable(key, val.dtype, (key,), fill_value=False)
                        if val.shape[0]:
                            v[:] = val
                    else:
                        scalars[key] = val
                g.setncattr("scalars", json.dumps(scalars, sort_keys=True))
        seg = {"file": name, "first_step": int(first_step), "last_step": int(last_step),
               "n_frames": int(n_frames), "rows": rows}
        manifest = dict(self._manifest)
        manifest["segments"] = [*self._manifest["segments"], seg]
        self._write_manifest(manifest)

    def clear(self) -> None:
        """Delete every segment and the manifest (a rebuild); keeps the lock."""
        self._need_writer()
        # First commit an empty manifest (atomic), then delete the now-orphan segments:
        # a crash in between leaves a valid empty store whose orphans the next open removes.
        self._write_manifest({"store_version": STORE_VERSION, "attrs": None, "segments": []})
        self._remove_orphans()
