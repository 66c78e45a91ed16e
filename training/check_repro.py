"""Checks that two runs of the same ppo.py command are the same run, bit for bit, as far as both went.

    python training/check_repro.py training/runs/default_s1 training/runs/default_s1_repro

Compares every progress.csv value except the timings (time/*) over the iterations both runs have, and
the agent's weights in every numbered checkpoint both runs wrote. A shorter rerun (a smaller
--total-timesteps, which only bounds the loop) checks a long run's reproducibility at a fraction of
its cost. Exits 1 on the first difference.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import torch


def rows(run: Path) -> list[dict[str, str]]:
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def main(a: Path, b: Path) -> int:
    ra, rb = rows(a), rows(b)
    n = min(len(ra), len(rb))
    keys = [k for k in ra[0] if not k.startswith("time/")]
    for i in range(n):
        for k in keys:
            if ra[i][k] != rb[i][k]:
                print(f"iteration {i + 1}: {k} differs: {ra[i][k]} vs {rb[i][k]}")
                return 1
    ckpts = sorted({p.name for p in (a / "checkpoints").glob("ckpt_*.pt")}
                   & {p.name for p in (b / "checkpoints").glob("ckpt_*.pt")})
    for name in ckpts:
        sa = torch.load(a / "checkpoints" / name, weights_only=False)["agent"]
        sb = torch.load(b / "checkpoints" / name, weights_only=False)["agent"]
        for k in sa:
            if not torch.equal(sa[k], sb[k]):
                print(f"{name}: weights {k} differ")
                return 1
    print(f"the same run: {n} iterations of {len(keys)} logged values each and {len(ckpts)} checkpoints' "
          f"weights equal ({ckpts[0] if ckpts else '-'} .. {ckpts[-1] if ckpts else '-'})")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
