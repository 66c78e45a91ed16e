"""onnxruntime's batch-1 latency on the same policy file as benches/inference.rs,
as an anchor for tract's figures (run both from benches/run.sh, same session).

    .venv/bin/python policy/benches/onnxruntime_anchor.py target/policy-bench/mlp_512_256.onnx

One intra-op and one inter-op thread (tract runs single-threaded), the same
fixed-seed observations as the Rust bench. Two timings: `InferenceSession.run`
(what a Python caller pays, binding overhead included) and `run_with_iobinding`
with the input and output bound once (closer to the kernel time). Prints
p50/p99/p99.9 over individually timed calls.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import onnxruntime as ort

N = 20_000
WARMUP = 1_000


def observations(n: int) -> np.ndarray:
    """The Rust bench's LCG, value for value."""
    s = 0x9E3779B97F4A7C15
    mask = (1 << 64) - 1
    out = np.empty((n, 23), dtype=np.float32)
    for i in range(n):
        for j in range(23):
            s = (s * 6364136223846793005 + 1442695040888963407) & mask
            out[i, j] = np.float32((s >> 40) / float(1 << 24)) * np.float32(2.0) - np.float32(1.0)
    return out


def report(name: str, lat_us: np.ndarray) -> None:
    p50, p99, p999 = np.percentile(lat_us, [50, 99, 99.9])
    print(f"onnxruntime {name}, {len(lat_us)} calls: p50 {p50:.2f} µs, p99 {p99:.2f} µs, "
          f"p99.9 {p999:.2f} µs, max {lat_us.max():.2f} µs")


def main() -> None:
    path = sys.argv[1]
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    t = time.perf_counter()
    sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    print(f"onnxruntime {ort.__version__} session creation: {(time.perf_counter() - t) * 1e3:.2f} ms")
    obs = observations(1024)
    rows = [obs[i : i + 1] for i in range(len(obs))]

    for i in range(WARMUP):
        sess.run(["action"], {"obs": rows[i % len(rows)]})
    lat = np.empty(N)
    clock = time.perf_counter_ns
    for i in range(N):
        x = rows[i % len(rows)]
        t0 = clock()
        sess.run(["action"], {"obs": x})
        lat[i] = (clock() - t0) / 1e3
    report("InferenceSession.run batch 1", lat)

    binding = sess.io_binding()
    x = np.zeros((1, 23), dtype=np.float32)
    y = np.zeros((1, 9), dtype=np.float32)
    binding.bind_cpu_input("obs", x)
    binding.bind_output("action", "cpu", 0, np.float32, [1, 9], y.ctypes.data)
    for i in range(WARMUP):
        x[:] = rows[i % len(rows)]
        sess.run_with_iobinding(binding)
    for i in range(N):
        x[:] = rows[i % len(rows)]
        t0 = clock()
        sess.run_with_iobinding(binding)
        lat[i] = (clock() - t0) / 1e3
    report("run_with_iobinding batch 1", lat)


if __name__ == "__main__":
    main()
