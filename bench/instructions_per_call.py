#!/usr/bin/env python3
"""Instructions per call of one function inside a benchmark, counted by valgrind callgrind.

Usage: bench/instructions_per_call.py BENCH_BINARY BENCHMARK_FILTER FUNCTION_SUBSTRING
  e.g. bench/instructions_per_call.py build/bench/bench_core \\
         'BM_Step/controller:0/dopri5:0$' 'Simulation::advance()'

Instruction counts do not depend on the machine's load, so they compare changes on a
shared machine where times do not. The count is inclusive (callees included) and divided
by the number of calls callgrind recorded from all callers. Needs a build without
AVX-512 code (valgrind 3.19 stops on it), that is, without AMSIM_NATIVE.
"""
import os
import re
import subprocess
import sys
import tempfile

binary, benchmark_filter, function = sys.argv[1:4]
with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "callgrind.out")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", binary,
                    f"--benchmark_filter={benchmark_filter}", "--benchmark_min_time=0.05"],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    lines = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=caller", out],
                           capture_output=True, text=True, check=True).stdout.splitlines()

# In the caller tree each function's line ("*") follows the lines of its callers ("<"),
# each of which ends with the call count "(N x)".
CALLER = re.compile(r"^\s*[\d,]+ \([^)]*\)\s+< ")
FUNCTION = re.compile(r"^\s*[\d,]+ \([^)]*\)\s+\* ")
callers = []
for line in lines:
    if CALLER.match(line):
        callers.append(line)
        continue
    if FUNCTION.match(line) and function in line:
        inclusive = int(line.split()[0].replace(",", ""))
        calls = sum(int(m.group(1).replace(",", "")) for c in callers
                    for m in [re.search(r"\(([\d,]+)x\)", c)] if m)
        if calls == 0:
            sys.exit(f"{function}: no recorded callers")
        print(f"{function}: {inclusive / calls:.0f} instructions per call ({calls} calls)")
        sys.exit(0)
    callers = []
sys.exit(f"{function}: not found in the profile of {benchmark_filter}")
