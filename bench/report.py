#!/usr/bin/env python3
"""Runs bench_core with repetitions and prints a Markdown table against the core's targets.

Usage: bench/report.py [build/bench/bench_core] [repetitions]

The machine is often shared, so each benchmark is repeated and both the median and the
minimum are shown: the minimum is the least-disturbed run, the median what a busy machine
gives. Times are wall-clock (real) and CPU per iteration. The verdict uses the best CPU
time: on an idle machine wall and CPU time agree for this single-threaded code, while on a
loaded one the wall time mostly measures the wait for a free CPU (compare the load average).
"""
import json
import subprocess
import sys
from collections import defaultdict

binary = sys.argv[1] if len(sys.argv) > 1 else "build/bench/bench_core"
repetitions = sys.argv[2] if len(sys.argv) > 2 else "5"

# Benchmark name -> (target in the benchmark's time unit, description).
TARGETS = {
    "BM_ModelEvaluate": (500.0, "model evaluation <= 0.5 us"),
    "BM_Step/controller:0/dopri5:0": (2000.0, "ANFTSMC+NDO RK4 step <= 2 us"),
    "BM_PaperScenario/min_time:2.000/real_time": (200.0, "paper scenario <= 0.2 s"),
}

out = subprocess.run(
    [binary, f"--benchmark_repetitions={repetitions}", "--benchmark_format=json"],
    check=True, capture_output=True, text=True).stdout
data = json.loads(out)

runs = defaultdict(list)
labels, units = {}, {}
for b in data["benchmarks"]:
    if b.get("run_type") != "iteration":
        continue
    runs[b["run_name"]].append((b["real_time"], b["cpu_time"]))
    labels[b["run_name"]] = b.get("label", "")
    units[b["run_name"]] = b["time_unit"]


def median(values):
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


ctx = data["context"]
print(f"bench_core, {ctx.get('num_cpus')} CPUs, load average {ctx.get('load_avg')}, "
      f"{repetitions} repetitions\n")
print("| benchmark | wall median | wall min | CPU median | CPU min | target |")
print("|---|---|---|---|---|---|")
for name, values in runs.items():
    wall = [r for r, _ in values]
    cpu = [c for _, c in values]
    unit = units[name]
    shown = name + (f" ({labels[name]})" if labels[name] else "")
    target = ""
    if name in TARGETS:
        limit, text = TARGETS[name]
        verdict = "met" if min(cpu) <= limit else "missed"
        target = f"{text}: {verdict}"
    print(f"| {shown} | {median(wall):.4g} {unit} | {min(wall):.4g} {unit} | "
          f"{median(cpu):.4g} {unit} | {min(cpu):.4g} {unit} | {target} |")
