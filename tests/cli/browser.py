"""Open a page in real headless Debian chromium: its DOM after load, console lines, a screenshot."""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000")


@dataclass
class PageLoad:
    dom: str
    console: list[str]
    screenshot: Path


def chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:  # CI installs it (apt-get install -y chromium); never skip silently
        raise RuntimeError("chromium is not installed: apt-get install -y chromium")
    return exe


def open_page(html_path: Path, workdir: Path, size: tuple[int, int] = (1200, 1800)) -> PageLoad:
    """Load a local file twice (DOM dump, then screenshot), each with a fresh profile."""
    url = html_path.resolve().as_uri()
    dom = subprocess.run(
        [chromium(), *FLAGS, f"--user-data-dir={workdir / 'profile-dom'}", "--dump-dom", url],
        capture_output=True, text=True, timeout=120, check=True)
    shot = workdir / "screenshot.png"
    subprocess.run(
        [chromium(), *FLAGS, f"--user-data-dir={workdir / 'profile-shot'}",
         f"--window-size={size[0]},{size[1]}", f"--screenshot={shot}", url],
        capture_output=True, text=True, timeout=120, check=True)
    console = [ln for ln in dom.stderr.splitlines() if ":CONSOLE" in ln or "Uncaught" in ln]
    return PageLoad(dom.stdout, console, shot)
