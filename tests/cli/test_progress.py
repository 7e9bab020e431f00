"""The progress bar: off without a tty, with -q and with --json; counts frames and bytes."""

from __future__ import annotations

import io

from collisio.cli.progress import ExtractionProgress, progress_enabled


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_enabled_only_on_a_tty():
    assert progress_enabled(quiet=False, json_output=False, stream=_Tty())
    assert not progress_enabled(quiet=False, json_output=False, stream=io.StringIO())
    assert not progress_enabled(quiet=True, json_output=False, stream=_Tty())
    assert not progress_enabled(quiet=False, json_output=True, stream=_Tty())


def test_counts_frames_and_bytes_without_drawing(capsys):
    with ExtractionProgress(None, 1000, enabled=False) as bar:
        bar.update(4, 400)
        bar(6, 20)  # the events layer's callback: (frames done, frames total)
        assert (bar.total_frames, bar.frames, bar.bytes) == (20, 6, 300)  # bytes pro rata
        bar.advance(2)
    assert (bar.frames, bar.bytes) == (8, 400)
    assert capsys.readouterr().err == ""


def test_draws_frames_and_mb_per_s(monkeypatch):
    err = _Tty()
    monkeypatch.setattr("sys.stderr", err)
    with ExtractionProgress(5, 5_000_000, enabled=True, desc="dump") as bar:
        for _ in range(5):
            bar.advance(1)
    text = err.getvalue()
    assert "dump" in text and "5/5 frames" in text and "MB/s" in text
