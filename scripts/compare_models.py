"""Compare the weights of two SB3 model zips: the largest absolute difference per tensor
and over all of them (0.0: the same weights, bit for bit). The README's reproduction
checks (a retrain against the shipped zip, one thread against two) were made with it.

Reads each zip's ``policy.pth`` with torch (no env is built), so it also compares models
whose envs are not at hand; the zips' other members (timestamps, system info) are ignored.

    python scripts/compare_models.py agents/models/bc_dagger_ppo.zip runs/rl/bc_dagger_ppo/best_model.zip
"""

from __future__ import annotations

import argparse
import io
import sys
import zipfile
from pathlib import Path


def policy_weights(path: Path) -> dict:
    """The ``policy.pth`` state dict of an SB3 zip."""
    import torch

    with zipfile.ZipFile(path) as z:
        return torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu")


def weight_differences(a: Path, b: Path) -> dict[str, float]:
    """Tensor name -> largest absolute difference.

    Raises:
        ValueError: the two policies do not have the same tensors and shapes.
    """
    wa, wb = policy_weights(a), policy_weights(b)
    if wa.keys() != wb.keys() or any(wa[k].shape != wb[k].shape for k in wa):
        raise ValueError(f"{a} and {b} hold policies of other shapes")
    return {k: float((wa[k] - wb[k]).abs().max()) if wa[k].numel() else 0.0 for k in wa}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--per-tensor", action="store_true", help="one line per tensor")
    args = ap.parse_args(argv)
    try:
        diffs = weight_differences(args.a, args.b)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.per_tensor:
        for name, d in diffs.items():
            print(f"{name:40s} {d:.3g}")
    print(f"largest weight difference: {max(diffs.values(), default=0.0):.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
