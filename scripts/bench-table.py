#!/usr/bin/env python3
"""Prints criterion's mean estimates (target/criterion/*/new/estimates.json) as a table."""
import json
import pathlib
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")
rows = []
for est in sorted(root.glob("**/new/estimates.json")):
    bench = json.loads((est.parent / "benchmark.json").read_text())
    mean = json.loads(est.read_text())["mean"]["point_estimate"]
    rows.append((bench["full_id"], mean))
for name, ns in rows:
    if ns >= 1e6:
        val = f"{ns / 1e6:.3f} ms"
    elif ns >= 1e3:
        val = f"{ns / 1e3:.3f} µs"
    else:
        val = f"{ns:.0f} ns"
    print(f"| `{name}` | {val} |")
