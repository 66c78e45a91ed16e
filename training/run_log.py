"""The trainer's run log: one row per iteration to progress.csv and TensorBoard, and the reward-terms
figure (rewards.png) drawn from the CSV."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


def plot_rewards(csv_path: Path, png_path: Path) -> None:
    """The four reward terms (mean per step, unweighted) and the total over training, like the paper's figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    x = np.array([float(r["global_step"]) for r in rows]) / 1e6
    fig, axes = plt.subplots(1, 5, figsize=(18, 3.2))
    for ax, term in zip(axes, ["dist", "rot", "handle", "open", "total"]):
        ax.plot(x, [float(r[f"reward/{term}"]) for r in rows])
        ax.set_title(f"r_{term}" if term != "total" else "total reward")
        ax.set_xlabel("env steps (M)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)


class Logger:
    """One row per iteration to progress.csv and TensorBoard."""

    def __init__(self, run: Path, resume: bool):
        from torch.utils.tensorboard import SummaryWriter

        self.csv_path = run / "progress.csv"
        self.tb = SummaryWriter(str(run / "tb"))
        self.fields: list[str] | None = None
        if resume and self.csv_path.exists():
            with open(self.csv_path) as f:
                self.fields = next(csv.reader(f), None)

    def write(self, row: dict) -> None:
        step = int(row["global_step"])
        for k, v in row.items():
            if k not in ("iteration", "global_step") and isinstance(v, (int, float)) and not math.isnan(v):
                self.tb.add_scalar(k, v, step)
        new = self.fields is None
        if new:
            self.fields = list(row.keys())
        with open(self.csv_path, "w" if new else "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)

    def close(self) -> None:
        self.tb.close()
