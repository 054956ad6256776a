#!/usr/bin/env python3
"""The README's speed table from the files scripts/bench-vs-pinocchio.sh writes.

    bench-vs-pinocchio-table.py OUT ROUNDS NATIVE MACHINE PIN_VERSION CXX RUSTC

OUT holds, per round r and variant (baseline, native): hfmc-<variant>-<r>.txt (criterion
medians, `id ns` per line) and pin-<variant>-<r>-{a,b}.txt (the harness's `id median min
max`, run before and after hfmc). Per round a ratio is hfmc / min(Pinocchio before, after);
the table gives the median over rounds and the min–max spread of the ratios.
"""
import statistics
import sys
from pathlib import Path

out, rounds, native = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1"
machine, pin_version, cxx, rustc = sys.argv[4:8]
variants = ["baseline"] + (["native"] if native else [])

CALLS = [
    ("rnea", "rnea"),
    ("crba", "crba"),
    ("coriolis", "computeCoriolisMatrix"),
    ("jacobian", "computeFrameJacobian (LOCAL)"),
    ("jdot_qdot", "forwardKinematics(q, v, 0) + getFrameAcceleration (LOCAL)"),
    ("forward_dynamics", "aba"),
    ("constrained_fd", "constraintDynamics, 3D contact"),
]
ROBOTS = ["ur5", "panda", "paper_arm"]
STEP_SUM = ["rnea", "crba", "jacobian", "jdot_qdot"]


def read(path: Path, col: int = 1) -> dict:
    d = {}
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) > col:
            d[parts[0]] = float(parts[col])
    return d


def load(variant: str):
    hf, pn = [], []
    for r in range(1, rounds + 1):
        hf.append(read(out / f"hfmc-{variant}-{r}.txt"))
        a = read(out / f"pin-{variant}-{r}-a.txt")
        b = read(out / f"pin-{variant}-{r}-b.txt")
        pn.append({k: min(a[k], b.get(k, a[k])) for k in a})
    return hf, pn


def fmt_time(ns: float) -> str:
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e4:
        return f"{ns / 1e3:.1f} µs"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.0f} ns"


def spread(xs):
    return statistics.median(xs), min(xs), max(xs)


def fmt_ratio(xs) -> str:
    m, lo, hi = spread(xs)
    return f"{m:.2f}× ({lo:.2f}–{hi:.2f})"


def verdict(value: float, goal: float, above: bool = False) -> str:
    ok = value >= goal if above else value <= goal
    return "met" if ok else "**not met**"


data = {v: load(v) for v in variants}
lines = []
lines.append(
    f"Measured by `scripts/bench-vs-pinocchio.sh` ({rounds} rounds, each: Pinocchio, hfmc, "
    "Pinocchio; per round the ratio to the faster Pinocchio run). Cells: median over rounds, "
    "ratio median (min–max over rounds). Machine: "
    f"{machine}; shared with other jobs. Pinocchio {pin_version} (PyPI `pin` headers and "
    f"libraries, {cxx}, -O3), hfmc with {rustc} (criterion medians, release profile). "
    "Baseline x86-64 on both sides" + ("; native: -march=native / target-cpu=native." if native else ".")
)
lines.append("")
head = "| call | robot | hfmc | Pinocchio | ratio |" + (" ratio, native |" if native else "") + " goal |"
sep = "|---|---|---|---|---|" + ("---|" if native else "") + "---|"
lines += [head, sep]
hf, pn = data["baseline"]
for call, pin_name in CALLS:
    for robot in ROBOTS:
        key = f"{call}/{robot}"
        if not all(key in h for h in hf) or not all(key in p for p in pn):
            continue
        ratios = [h[key] / p[key] for h, p in zip(hf, pn)]
        goal = ""
        if robot in ("ur5", "panda"):
            goal = f"≤ 0.7×: {verdict(statistics.median(ratios), 0.7)}"
        row = (
            f"| `{call}` vs `{pin_name}` | {robot} | {fmt_time(statistics.median(h[key] for h in hf))} | "
            f"{fmt_time(statistics.median(p[key] for p in pn))} | {fmt_ratio(ratios)} |"
        )
        if native:
            nh, npn = data["native"]
            row += f" {fmt_ratio([h[key] / p[key] for h, p in zip(nh, npn)])} |"
        lines.append(row + f" {goal} |")

for step, robot in (("control_step/ur5_sphere", "ur5"), ("control_step/paper_arm", "paper_arm")):
    if not all(step in h for h in hf):
        continue
    sums = [sum(p[f"{c}/{robot}"] for c in STEP_SUM) for p in pn]
    ratios = [h[step] / s for h, s in zip(hf, sums)]
    t = statistics.median(h[step] for h in hf)
    goal = f"≤ 0.5×: {verdict(statistics.median(ratios), 0.5)}"
    if robot == "paper_arm":
        goal += f"; ≤ 2 µs: {verdict(t, 2000.0)}"
    row = (
        f"| `{step}` (hybrid controller (34), computed torque) vs rnea + crba + Jacobian + J̇q̇ "
        f"| {robot} | {fmt_time(t)} | {fmt_time(statistics.median(sums))} | {fmt_ratio(ratios)} |"
    )
    if native:
        nh, npn = data["native"]
        nr = [h[step] / sum(p[f"{c}/{robot}"] for c in STEP_SUM) for h, p in zip(nh, npn)]
        row += f" {fmt_ratio(nr)} |"
    lines.append(row + f" {goal} |")

lines.append("")
lines.append("| benchmark | hfmc (median, min–max over rounds) | goal |")
lines.append("|---|---|---|")
for key, goal_ns, what in (
    ("simulate/polish_sphere", 2.5e6, "whole 3 s run, set-up included, states recorded"),
    ("simulate/polish_sphere_full", 5e6, "the same with full recording, as the example"),
    ("simulate/rhs", 2e3, "one right-hand side of the closed loop"),
):
    xs = [h[key] for h in hf if key in h]
    if not xs:
        continue
    m, lo, hi = spread(xs)
    lines.append(
        f"| `{key}` ({what}) | {fmt_time(m)} ({fmt_time(lo)}–{fmt_time(hi)}) | "
        f"≤ {fmt_time(goal_ns)}: {verdict(m, goal_ns)} |"
    )
# run_batch: pairs of (1-thread, 2-thread) batch times from benches/batch_speedup.rs, every
# pair measured back to back (the order alternating), over all rounds
pairs = []
for f in sorted(out.glob("batch-baseline-*.txt")):
    for line in f.read_text().split("\n"):
        if line.strip():
            t1, t2 = map(float, line.split())
            pairs.append((t1, t2))
if pairs:
    m, lo, hi = spread([a / b for a, b in pairs])
    lines.append(
        f"| `run_batch` of 16 paper runs, 2 threads vs 1 ({len(pairs)} back-to-back pairs, "
        f"`benches/batch_speedup.rs`): {fmt_time(statistics.median(a for a, _ in pairs))} → "
        f"{fmt_time(statistics.median(b for _, b in pairs))} | speed-up {m:.2f}× ({lo:.2f}–{hi:.2f}) | "
        f"≥ 1.8×: {verdict(m, 1.8, above=True)} |"
    )
print("\n".join(lines))
