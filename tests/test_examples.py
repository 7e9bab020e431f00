"""The examples run, on the fixtures, and produce what they say."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

pytestmark = pytest.mark.slow


def test_fixtures_walkthrough(tmp_path):
    proc = subprocess.run([sys.executable, str(EXAMPLES / "fixtures_walkthrough.py"),
                           str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.splitlines()[0].startswith("1501 frames, steps 119000..120500 every 1, 15 ")
    assert "D = 6 d (flows): 1501 frames extracted, 0 already stored" in out
    assert "D = 3 d (clogs): 8501 frames extracted, 0 already stored" in out
    assert "in the D x D window" in out and "Table I" in out
    for n in (4, 5, 6, 7):
        png = tmp_path / "figures" / f"fig{n}.png"
        assert png.stat().st_size > 5000
        assert f"wrote {png}" in out
    assert (tmp_path / "silo_D6_flow.nc").is_file()
    # a second run resumes: nothing is extracted again
    again = subprocess.run([sys.executable, str(EXAMPLES / "fixtures_walkthrough.py"),
                            str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert "D = 6 d (flows): 0 frames extracted, 1501 already stored" in again.stdout
