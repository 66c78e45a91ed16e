"""The README's headline table from `ftc eval --json` files (stdlib only).

    python3 scripts/results_table.py results/eval_policy_default.json results/eval_ik*.json
    python3 scripts/results_table.py --motion results/eval_ik-fault-aware.json
    python3 scripts/results_table.py --report results/report.json
    python3 scripts/results_table.py --ceiling results/report.json

With `--report`: the same table from `ftc report --out` JSON, over its headline cells (no fault and
the paper's fault on panda_joint3 under each schedule), every controller of the report.

One row per scenario, one column per controller: strict success % with its
95 % Wilson interval, the paper's success %, and the reflexes that ended
episodes (by name, % of the episodes). With `--motion`: per scenario and
controller, the peak TCP speed, the mean share of physics steps within the
Cartesian limits, and the episodes in which a joint not in fault motion
passed its acceleration limit, with the worst ratio (all measured at the
physics rate). With `--ceiling`: per controller of a report, the mean strict success % over the matrix
cells (every arm joint × schedule, fault models paper, locked and limp, the 100-episode headline cells
left out) whose feasibility ceiling is at least 50 %, and how many of those cells are below 90 %.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

SHORT = {
    "joint_velocity_violation": "velocity",
    "cartesian_reflex": "cartesian",
}


def cell(row: dict) -> str:
    n = row["episodes"]
    text = (
        f"**{100 * row['success_strict_rate']:.0f}** "
        f"[{100 * row['success_strict_ci95_low']:.0f}, {100 * row['success_strict_ci95_high']:.0f}]"
        f" · {100 * row['success_rate']:.0f}"
    )
    if row["reflexes"]:
        names = ", ".join(
            f"{SHORT.get(k, k)} {100 * v / n:.0f} %" for k, v in sorted(row["reflexes"].items())
        )
        text += f" · reflex: {names}"
    return text


def motion(paths: list[str]) -> None:
    print("| controller | scenario | peak TCP m/s | within Cartesian limits % | episodes past a joint's acceleration limit | worst acceleration / limit |")
    print("|---|---|---|---|---|---|")
    for p in paths:
        run = json.loads(Path(p).read_text())
        for row in run["scenarios"]:
            acc = [o["peak_joint_acceleration_ratio"] for o in row["outcomes"]]
            over = sum(a > 1.0 for a in acc)
            print(
                f"| `{run['controller']}` | {row['scenario']} | {row['peak_tcp_speed']:.2f} | "
                f"{100 * row['within_cartesian_limits_fraction']:.1f} | {over} of {len(acc)} | {max(acc):.2f} |"
            )


def report(paths: list[str]) -> None:
    """Several reports of the same cells and seed merge: a controller takes its results from the last
    report that has it (e.g. a newly shipped policy evaluated with the yardstick alone)."""
    docs = [json.loads(Path(p).read_text()) for p in paths]
    key = ("scenario", "joint", "model")
    for d in docs[1:]:
        if d["seed"] != docs[0]["seed"]:
            raise SystemExit(f"reports of seeds {docs[0]['seed']} and {d['seed']} do not pair their episodes")
    names: list[str] = []
    source: dict[str, dict] = {}
    for d in docs:
        for c in d["controllers"]:
            if c["controller"] not in names:
                names.append(c["controller"])
            source[c["controller"]] = {tuple(x[k] for k in key): x for x in d["cells"]}
    rows = [c for c in docs[0]["cells"] if c["headline_cell"]]
    print("| scenario | " + " | ".join(f"`{n}`" for n in names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for c in rows:
        k = tuple(c[x] for x in key)
        print(f"| {c['scenario']} | " + " | ".join(cell(source[n][k]["results"][n]) for n in names) + " |")


def ceiling(paths: list[str]) -> None:
    d = json.loads(Path(paths[0]).read_text())
    names = {m["model"]: m["name"] for m in d["models"]}
    feasible = {(x["model"], x["joint"]): x["feasible_rate"] for x in d["feasibility"] if x.get("checked")}
    cells = [
        c for c in d["cells"]
        if c["joint"] and not c["headline_cell"]
        and feasible.get((names.get(c["model"], c["model"]), c["joint"]), 0.0) >= 0.5
    ]
    print(f"| controller | mean strict success % over the {len(cells)} cells with a ceiling ≥ 50 % | cells below 90 % |")
    print("|---|---|---|")
    for c in d["controllers"]:
        n = c["controller"]
        rates = [x["results"][n]["success_strict_rate"] for x in cells]
        print(f"| `{n}` | {100 * sum(rates) / len(rates):.1f} | {sum(r < 0.9 for r in rates)} of {len(rates)} |")


def main(paths: list[str]) -> None:
    if paths and paths[0] == "--ceiling":
        ceiling(paths[1:])
        return
    if paths and paths[0] == "--motion":
        motion(paths[1:])
        return
    if paths and paths[0] == "--report":
        report(paths[1:])
        return
    runs = [json.loads(Path(p).read_text()) for p in paths]
    scenarios = [r["scenario"] for r in runs[0]["scenarios"]]
    print("| scenario | " + " | ".join(f"`{r['controller']}`" for r in runs) + " |")
    print("|---" * (len(runs) + 1) + "|")
    for k, name in enumerate(scenarios):
        print(f"| {name} | " + " | ".join(cell(r["scenarios"][k]) for r in runs) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
