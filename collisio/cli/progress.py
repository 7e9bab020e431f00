"""A tqdm progress bar for extraction: frames done, MB/s read, and ETA.

The bar is written to stderr, and only when stderr is a terminal and the user
did not ask for quiet (``-q``) or machine output (``--json``): in a pipe, in
CI or under ``CliRunner`` nothing is printed.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["progress_enabled", "ExtractionProgress"]


def progress_enabled(*, quiet: bool, json_output: bool, stream: IO[str] | None = None) -> bool:
    """Whether a progress bar should be drawn.

    Parameters
    ----------
    quiet, json_output : bool
        The ``-q`` and ``--json`` flags.
    stream : file, optional
        The stream the bar would go to (default ``sys.stderr``).
    """
    stream = sys.stderr if stream is None else stream
    if quiet or json_output:
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class ExtractionProgress:
    """Progress of one extraction: frames (the bar), MB/s of dump input, and ETA.

    Use as a context manager; call :meth:`update` with the *cumulative*
    frames and bytes processed (the form the events layer reports), or
    :meth:`advance` with increments.

    Parameters
    ----------
    total_frames : int or None
        Frames to process (None when unknown: no ETA).
    total_bytes : int
        Size of the dump input, bytes (for the MB/s figure).
    enabled : bool
        Draw the bar (see :func:`progress_enabled`).
    desc : str
        Label in front of the bar.
    """

    def __init__(self, total_frames: int | None, total_bytes: int, *, enabled: bool,
                 desc: str = "extracting") -> None:
        self.total_frames = total_frames
        self.total_bytes = int(total_bytes)
        self.enabled = enabled
        self.desc = desc
        self.frames = 0
        self.bytes = 0
        self._bar: Any = None
        self._t0 = 0.0

    def __enter__(self) -> ExtractionProgress:
        self._t0 = time.perf_counter()
        if self.enabled:
            import shutil

            from tqdm import tqdm

            # a pty without a size (e.g. under `script`) reports 0 columns: fall back to 100
            ncols = shutil.get_terminal_size((100, 20)).columns or 100
            self._bar = tqdm(
                total=self.total_frames, desc=self.desc, unit="frame", file=sys.stderr,
                ncols=ncols, leave=True,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} frames "
                           "[{elapsed}<{remaining}{postfix}]",
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    @property
    def mb_per_s(self) -> float:
        """Dump bytes processed per second of wall time so far, MB/s (1 MB = 1e6 B)."""
        elapsed = time.perf_counter() - self._t0
        return self.bytes / 1e6 / elapsed if elapsed > 0 else 0.0

    def update(self, frames_done: int, bytes_done: int | None = None) -> None:
        """Set the cumulative frames (and bytes) processed."""
        self.advance(frames_done - self.frames,
                     None if bytes_done is None else bytes_done - self.bytes)

    def advance(self, frames: int = 1, nbytes: int | None = None) -> None:
        """Add ``frames`` frames and ``nbytes`` bytes (estimated pro rata when None)."""
        self.frames += frames
        if nbytes is None and self.total_frames:
            nbytes = int(round(self.total_bytes * frames / self.total_frames))
        self.bytes += int(nbytes or 0)
        if self._bar is not None:
            self._bar.set_postfix_str(f"{self.mb_per_s:.1f} MB/s", refresh=False)
            self._bar.update(frames)

    def __call__(self, frames_done: int, frames_total: int | None = None) -> None:
        """``progress(frames_done, frames_total)``, the callback of the extraction.

        Frames are cumulative; the total (frames still to process) fixes the
        ETA, and the bytes read are estimated pro rata of the input size.
        """
        if frames_total and frames_total != self.total_frames:
            self.total_frames = int(frames_total)
            if self._bar is not None:
                self._bar.reset(total=self.total_frames)
                self._bar.update(self.frames)
        nbytes = (int(round(self.total_bytes * frames_done / self.total_frames))
                  if self.total_frames else None)
        self.update(frames_done, nbytes)
