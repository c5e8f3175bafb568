"""Every ```python block of the README runs as written (each in a fresh subprocess)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.DOTALL | re.MULTILINE)


def python_blocks() -> list[str]:
    return BLOCK.findall((ROOT / "README.md").read_text(encoding="utf-8"))


def test_the_readme_has_python_blocks():
    blocks = python_blocks()
    assert len(blocks) >= 3
    assert any("make_planner" in b for b in blocks) and any(
        "agents.bench.load" in b for b in blocks
    )


@pytest.mark.integration
@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block_runs(index, tmp_path):
    code = python_blocks()[index]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, f"README block {index} failed:\n{code}\n{proc.stderr}"
    # It leaves the folder it ran in as it found it: a store it left there would be refused
    # by the next version of the code (a store made by other code is never mixed in), and
    # the block would fail for a reader who runs it again after an upgrade.
    assert sorted(p.name for p in tmp_path.iterdir()) == [], f"README block {index} left files"
