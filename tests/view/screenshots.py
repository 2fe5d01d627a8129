"""Regenerate docs/figures/view_live.png and view_replay.png (not a test):

    .venv/bin/python tests/view/screenshots.py

Live: ``floats serve --view`` (double-50, wind D, seed 3, x10) steered by ``floats control``
(IT2 FOU 20), the page captured in headless Chromium once the boat is on its second leg.
Replay: ``floats view`` of a small stored grid, T1 against IT2 FOU 20 on double-50 in wind D
(replicate 0, the same wind series), the slider at the end.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from browser import Browser  # noqa: E402

FIGURES = HERE.parent.parent / "docs" / "figures"
GRID = """
name = "view-demo"
root_seed = 3
replicates = 1
courses = ["double-50"]
winds = ["D"]
keep_trace = "all"
[[controllers]]
kind = "t1"
[[controllers]]
kind = "it2"
fou = [20]
"""


def _floats(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "floats.cli", *args], text=True, **kw)


def _wait_url(proc, pattern):
    while True:
        line = proc.stderr.readline()
        if not line:
            raise RuntimeError("process ended")
        if m := re.search(pattern, line):
            return m


def live(path: Path) -> None:
    srv = _floats("serve", "--port", "0", "--view", "--view-port", "0", "--course", "double-50",
                  "--wind", "D", "--seed", "3", "--speed", "10", "--linger", "3",
                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    port = int(_wait_url(srv, r"listening on [\d.]+:(\d+)").group(1))
    url = _wait_url(srv, r"view at (\S+)").group(1)
    ctl = _floats("control", "--port", str(port), "--controller", "it2", "--fou", "20",
                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with Browser(1280, 720) as br:
            br.goto(url)
            br.wait_for("+document.querySelector('#boats tbody tr').dataset.wp >= 2 && "
                        "+document.querySelector('#boats tbody tr').dataset.y > 560",
                        timeout=120)
            br.screenshot(path)
            assert not br.console, br.console
    finally:
        ctl.wait(120)
        srv.wait(60)


def replay(path: Path) -> None:
    with tempfile.TemporaryDirectory() as d:
        cfg = Path(d) / "grid.toml"
        cfg.write_text(GRID)
        subprocess.run([sys.executable, "-m", "floats.cli", "run", str(cfg), "--out",
                        f"{d}/exp", "--quiet"], check=True)
        view = _floats("view", f"{d}/exp", "--course", "double-50", "--wind", "D",
                       "--replicate", "0", "--controller", "t1", "--compare", "it2-fou20",
                       "--port", "0", stderr=subprocess.PIPE)
        url = _wait_url(view, r"serving (\S+)").group(1)
        try:
            with Browser(1280, 720) as br:
                br.goto(url)
                br.wait_for("window.floatsView && typeof floatsView.seek === 'function'")
                br.eval("floatsView.pause(); floatsView.seek(document.getElementById('slider')"
                        ".max)")
                time.sleep(0.3)
                br.screenshot(path)
                assert not br.console, br.console
        finally:
            view.terminate()
            view.wait(20)


if __name__ == "__main__":
    FIGURES.mkdir(parents=True, exist_ok=True)
    live(FIGURES / "view_live.png")
    replay(FIGURES / "view_replay.png")
    print(f"wrote {FIGURES / 'view_live.png'} and {FIGURES / 'view_replay.png'}")
