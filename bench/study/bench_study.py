#!/usr/bin/env python3
"""The study benchmark (docs/performance.md): a 200-run study of the paper scenario with
--jobs 1 and --jobs N, against N x the single-run time.

  parallel efficiency = 200 x single-run time / (N x wall time of the N-thread study)
                        (target >= 90%, i.e. wall <= 1.11 x single x 200 / N)
  per-run overhead    = (wall of a 200-run study of 1-step runs - wall of a 1-run one) / 199,
                        as a fraction of the single-run time (target < 1%)

Wall and CPU times are printed: on a shared machine the wall times carry the load.
usage: bench/study/bench_study.py [--amsim build/amsim] [--runs 200] [--jobs 2]"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "../.."))


def timed(argv):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def study(amsim, tmp, spec, jobs, name):
    path = os.path.join(tmp, name + ".json")
    with open(path, "w") as f:
        json.dump(spec, f)
    return timed([amsim, "study", path, "--out", os.path.join(tmp, name), "--jobs", str(jobs)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--amsim", default=os.path.join(ROOT, "build/amsim"))
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--singles", type=int, default=5)
    args = ap.parse_args()
    # Monte Carlo on the paper scenario: each run its own model error, so no two are alike.
    paper = {"base": "paper", "random": {"uncertainty.M_scale": {"dist": "uniform", "low": 0.75, "high": 0.85}},
             "samples": args.runs, "seed": 1}
    with tempfile.TemporaryDirectory() as tmp:
        singles = [timed([args.amsim, "run", "--scenario", "paper", "--json"]) for _ in range(args.singles)]
        single_wall = statistics.median(w for w, _ in singles)
        single_cpu = statistics.median(c for _, c in singles)
        tiny = {**paper, "base": {"preset": "paper", "duration": 1e-4}}
        tiny_one = study(args.amsim, tmp, {**tiny, "samples": 1}, 1, "tiny1")
        tiny_all = study(args.amsim, tmp, tiny, 1, "tiny")
        serial = study(args.amsim, tmp, paper, 1, "serial")
        parallel = study(args.amsim, tmp, paper, args.jobs, "parallel")
    n = args.runs
    overhead = (tiny_all[0] - tiny_one[0]) / (n - 1)
    print(f"load average before/after: {os.getloadavg()}")
    print(f"single run (median of {args.singles}): wall {single_wall:.3f} s, cpu {single_cpu:.3f} s")
    print(f"{n}-run study, --jobs 1: wall {serial[0]:.1f} s, cpu {serial[1]:.1f} s")
    print(f"{n}-run study, --jobs {args.jobs}: wall {parallel[0]:.1f} s, cpu {parallel[1]:.1f} s")
    print(f"target wall <= 1.11 x {single_wall:.3f} x {n} / {args.jobs} = {1.11 * single_wall * n / args.jobs:.1f} s")
    print(f"parallel efficiency vs single runs: {n * single_wall / (args.jobs * parallel[0]):.1%} (wall), "
          f"vs the --jobs 1 study: {serial[0] / (args.jobs * parallel[0]):.1%} (wall); "
          f"cpu per run {parallel[1] / n:.3f} s at --jobs {args.jobs} vs {single_cpu:.3f} s alone")
    print(f"per-run overhead: {overhead * 1e3:.2f} ms = {overhead / single_wall:.3%} of a run "
          f"(1-step runs: {tiny_one[0]:.3f} s for 1, {tiny_all[0]:.3f} s for {n})")


if __name__ == "__main__":
    main()
