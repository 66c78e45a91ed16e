#!/usr/bin/env bash
# Batch-1 inference latency of the paper's actor shape (23-512-256-9 MLP,
# fixed-seed random weights): tract through OnnxPolicy::act (criterion bench
# `inference`) and onnxruntime (onnxruntime_anchor.py) on the same file, one
# after the other in the same session. Both single-threaded.
#
#     policy/benches/run.sh            # from anywhere in the repo
#     PYTHON=/path/to/python policy/benches/run.sh
#
# Writes target/policy-bench/{mlp_512_256.onnx,tract.txt,onnxruntime.txt}.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-.venv/bin/python}
OUT="$PWD/target/policy-bench"
mkdir -p "$OUT"
"$PY" policy/tests/fixtures/make_fixtures.py --bench "$OUT"
echo "machine: $(nproc) cores, $(uname -m); load average: $(cut -d' ' -f1-3 /proc/loadavg)"
FTC_BENCH_POLICY="$OUT/mlp_512_256.onnx" cargo bench -p ftc-policy --bench inference -- \
  --warm-up-time 1 --measurement-time 5 2>&1 | tee "$OUT/tract.txt"
"$PY" policy/benches/onnxruntime_anchor.py "$OUT/mlp_512_256.onnx" 2>&1 | tee "$OUT/onnxruntime.txt"
