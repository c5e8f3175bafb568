"""The `lunar-nav` command line, through the real entry point in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys


def run_cli(*args, cwd=None):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    return subprocess.run(
        [sys.executable, "-m", "agents.cli", *args], capture_output=True, text=True, env=env,
        cwd=cwd, timeout=300,
    )  # fmt: skip


def test_demo_writes_gif_and_png(tmp_path):
    out = tmp_path / "demo.gif"
    res = run_cli(
        "demo", "--scenario", "field", "--seed", "1", "--max-steps", "60", "--out", str(out)
    )
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 1000
    assert out.with_suffix(".png").stat().st_size > 1000
    assert "status=" in res.stdout


def test_demo_bad_policy_is_one_line_error(tmp_path):
    res = run_cli("demo", "--policy", "teleport", "--out", str(tmp_path / "x.gif"))
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    assert "teleport" in res.stderr
