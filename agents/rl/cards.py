"""Model cards: the JSON written next to every model zip (same stem, ``.json``).

A card says what the model is and how to remake it: ``algo``, ``env_id`` (and
``env_ids`` when trained on several), ``env_kwargs``, ``obs`` and ``encoder`` (how
`agents.policies.sb3` builds the observation), ``wrappers``, ``seed``, the seed ranges,
``timesteps`` (env steps, expert steps included), ``wall_time_s``, ``commit``, ``command``
(the command line that made it), ``validation`` (the last validation figures) and
``evaluation`` (filled by ``scripts/ship_model.py`` from benchmark stores).
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from agents.rl.seeds import RANGES


def git_commit() -> str:
    """The checkout's commit, with ``+dirty`` when files differ from it; "unknown" outside git."""
    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return sha + ("+dirty" if dirty else "")


def command_line(argv: list[str] | None = None) -> str:
    """The command as a user would type it (``lunar-nav train ...``)."""
    argv = sys.argv if argv is None else argv
    return "lunar-nav " + " ".join(shlex.quote(a) for a in argv)


def seed_ranges() -> dict[str, list[int]]:
    return {k: [r.start, r.stop - 1] for k, r in RANGES.items()}


def write_card(path: Path, card: dict[str, Any]) -> Path:
    """Write `card` (a `dict`) as ``path`` (a ``.json`` next to the zip); returns the path."""
    from agents.policies import jsonable

    path = Path(path).with_suffix(".json")
    path.write_text(json.dumps(jsonable(card), indent=2, sort_keys=True) + "\n")
    return path


def read_card(path: Path) -> dict[str, Any]:
    return json.loads(Path(path).with_suffix(".json").read_text())


class WallClock:
    """Wall time spent on a run folder, kept in ``wall_time_s.txt`` across kills.

    The total read at construction (0 for a new run) plus the time since; `tick` writes it,
    so a killed run loses at most the time since its last tick, and the card of a resumed
    run counts every segment, the work redone after a kill included (the time it cost).
    """

    def __init__(self, out: Path, fallback_s: float = 0.0) -> None:
        # fallback_s: the total of a run folder made before this file was kept.
        self.path = Path(out) / "wall_time_s.txt"
        self.before = float(self.path.read_text()) if self.path.exists() else fallback_s
        self.t0 = time.perf_counter()

    @property
    def total(self) -> float:
        return self.before + time.perf_counter() - self.t0

    def tick(self) -> float:
        total = self.total
        self.path.write_text(f"{total:.1f}\n")
        return total
