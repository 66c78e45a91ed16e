#!/usr/bin/env python3
"""Forward kinematics and Jacobian of the Panda in Pinocchio next to ftc's own
kinematics (`cargo bench -p ftc-core --bench kinematics`), same run.

Pinocchio loads OUR assets/panda.urdf; the two finger joints are locked
(`buildReducedModel`), leaving the 7-joint chain from panda_link0 to the tip
frame panda_hand_tcp that `ftc_core::kinematics::ArmKinematics` models.
Calls timed, over 1024 fixed random configurations within the joint limits
(numpy seed 1), cycled:

- forward:              forwardKinematics + updateFramePlacement (the TCP pose)
- forward_and_jacobian: computeFrameJacobian(LOCAL_WORLD_ALIGNED), which also
                        leaves the TCP pose in data.oMf (checked); ftc's
                        Jacobian is the same geometric one (base-frame axes,
                        TCP origin, linear rows first)

Pinocchio is timed twice: from Python (what a Python caller pays, binding
overhead included), and, when a C++ compiler and Eigen's headers are found
(`apt-get install libeigen3-dev`, or EIGEN_INCLUDE=<dir>), from a small C++
program compiled here against the wheel's Pinocchio headers (header-only
algorithms, -O3 -DNDEBUG, no -march=native, like the Rust build): the
like-for-like figure. The wheel ships no urdfdom headers, so Python hands
the C++ program the parsed tree's joint placements and the TCP frame, and
the TCP position of one configuration is checked against Python's.

The Rust figures are criterion's medians (target/criterion/<bench>/new/
estimates.json) over 1000 short samples (--measurement-time 2
--sample-size 1000, about 2 ms each); Pinocchio's are likewise medians over
short samples (5000 calls in C++, 500 in Python) by the wall clock, so that
the samples a loaded machine preempted drop out of both alike. The median
by the thread's CPU time is printed beside Pinocchio's.

    .venv/bin/python scripts/bench_pinocchio.py [--no-cargo] [--samples 301]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "assets" / "panda.urdf"
TIP = "panda_hand_tcp"
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
N_CONFIGS = 1024

CPP = r"""
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

using namespace pinocchio;

static double thread_cpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static SE3 read_se3(std::istream& in) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) in >> R(r, c);
  in >> t[0] >> t[1] >> t[2];
  return SE3(R, t);
}

// The kinematic tree as Python's Pinocchio parsed it from the URDF (fingers
// locked): lines "joint NAME TYPE PARENT R(9, row-major) t(3)" and
// "frame NAME PARENT_JOINT R t". Only placements matter for these algorithms.
static Model read_model(const char* path) {
  Model model;
  std::ifstream in(path);
  std::string kind, name, type;
  while (in >> kind >> name) {
    if (kind == "joint") {
      JointIndex parent;
      in >> type >> parent;
      SE3 M = read_se3(in);
      JointIndex j;
      if (type == "JointModelRX") j = model.addJoint(parent, JointModelRX(), M, name);
      else if (type == "JointModelRY") j = model.addJoint(parent, JointModelRY(), M, name);
      else if (type == "JointModelRZ") j = model.addJoint(parent, JointModelRZ(), M, name);
      else { fprintf(stderr, "unsupported joint type %s\n", type.c_str()); exit(2); }
      model.appendBodyToJoint(j, Inertia::Random(), SE3::Identity());
    } else {
      JointIndex parent;
      in >> parent;
      SE3 M = read_se3(in);
      model.addFrame(Frame(name, parent, M, OP_FRAME));
    }
  }
  return model;
}

// argv: model.txt tip configs.bin n_configs repeats calls_per_repeat
int main(int argc, char** argv) {
  Model model = read_model(argv[1]);
  Data data(model);
  const FrameIndex fid = model.getFrameId(argv[2]);
  const int n = atoi(argv[4]), repeats = atoi(argv[5]), calls = atoi(argv[6]);
  std::vector<Eigen::VectorXd> qs(n, Eigen::VectorXd(model.nq));
  std::ifstream f(argv[3], std::ios::binary);
  for (auto& q : qs) f.read(reinterpret_cast<char*>(q.data()), sizeof(double) * model.nq);
  Data::Matrix6x J = Data::Matrix6x::Zero(6, model.nv);
  double sink = 0.0;
  auto fk = [&](int i) {
    forwardKinematics(model, data, qs[i]);
    updateFramePlacement(model, data, fid);
    sink += data.oMf[fid].translation()[0];
  };
  auto fkj = [&](int i) {
    computeFrameJacobian(model, data, qs[i], fid, LOCAL_WORLD_ALIGNED, J);
    sink += data.oMf[fid].translation()[0] + J(0, 0);
  };
  auto bench = [&](const char* name, auto&& call) {
    std::vector<double> cpu, wall;
    for (int r = 0; r <= repeats; ++r) {
      auto w0 = std::chrono::steady_clock::now();
      double c0 = thread_cpu();
      int i = 0;
      for (int k = 0; k < calls; ++k) {
        i = (i + 1) % n;
        call(i);
      }
      double c = thread_cpu() - c0;
      double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      if (r > 0) {  // the first is a warm-up
        cpu.push_back(1e9 * c / calls);
        wall.push_back(1e9 * w / calls);
      }
    }
    printf("%s %.3f %.3f %.3f %.3f\n", name, median(cpu), median(wall),
           *std::min_element(wall.begin(), wall.end()), *std::max_element(wall.begin(), wall.end()));
  };
  bench("forward", fk);
  bench("forward_and_jacobian", fkj);
  // A check that both paths agree on the TCP pose of configuration 0.
  forwardKinematics(model, data, qs[0]);
  updateFramePlacement(model, data, fid);
  Eigen::Vector3d p = data.oMf[fid].translation();
  computeFrameJacobian(model, data, qs[0], fid, LOCAL_WORLD_ALIGNED, J);
  printf("check %.3e %.12f %.12f %.12f %g\n", (p - data.oMf[fid].translation()).norm(), p[0], p[1], p[2], sink);
  return 0;
}
"""


def arm_model():
    full = pin.buildModelFromUrdf(str(URDF))
    lock = [full.getJointId(n) for n in FINGERS]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    return model


def model_text(model) -> str:
    """The kinematic tree of `model` for the C++ program (see read_model there)."""
    se3 = lambda M: " ".join(f"{x:.17g}" for x in [*M.rotation.reshape(-1), *M.translation])
    lines = []
    for j in range(1, model.njoints):
        lines.append(
            f"joint {model.names[j]} {model.joints[j].shortname()} {model.parents[j]} {se3(model.jointPlacements[j])}"
        )
    f = model.frames[model.getFrameId(TIP)]
    lines.append(f"frame {f.name} {f.parentJoint} {se3(f.placement)}")
    return "\n".join(lines) + "\n"


def configurations(model, n=N_CONFIGS, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return [np.ascontiguousarray(lo + (hi - lo) * rng.random(model.nq)) for _ in range(n)]


def time_python(model, qs, repeats, calls):
    data = model.createData()
    fid = model.getFrameId(TIP)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    n = len(qs)

    def fk(i):
        pin.forwardKinematics(model, data, qs[i])
        pin.updateFramePlacement(model, data, fid)

    def fkj(i):
        pin.computeFrameJacobian(model, data, qs[i], fid, lwa)

    # The two paths agree on the TCP pose.
    fk(0)
    p = data.oMf[fid].translation.copy()
    fkj(0)
    assert np.allclose(p, data.oMf[fid].translation, atol=1e-12), "computeFrameJacobian left another TCP pose"

    out = {}
    for name, call in (("forward", fk), ("forward_and_jacobian", fkj)):
        cpu, wall = [], []
        for r in range(repeats + 1):
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            i = 0
            for _ in range(calls):
                i = (i + 1) % n
                call(i)
            c, w = time.thread_time_ns() - c0, time.perf_counter_ns() - w0
            if r:
                cpu.append(c / calls)
                wall.append(w / calls)
        out[name] = {"cpu_ns": statistics.median(cpu), "wall_ns": statistics.median(wall)}
    return out


def cmeel_prefix():
    """The `cmeel.prefix` folder the pinocchio wheel installed into (headers, libraries)."""
    for d in Path(pin.__file__).resolve().parents:
        if d.name == "cmeel.prefix":
            return d
    try:
        import cmeel

        return Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix"
    except ImportError:
        return None


def find_eigen():
    for d in (os.environ.get("EIGEN_INCLUDE"), "/usr/include/eigen3", "/usr/local/include/eigen3"):
        if d and (Path(d) / "Eigen" / "Core").exists():
            return d
    prefix = cmeel_prefix()
    for cand in (prefix / "include" / "eigen3", prefix / "include") if prefix else ():
        if (cand / "Eigen" / "Core").exists():
            return str(cand)
    return None


def time_cpp(model, qs, repeats, calls):
    """The C++ figures, or None (with the reason printed) if it cannot be built."""
    cxx = os.environ.get("CXX") or shutil.which("g++") or shutil.which("clang++")
    eigen = find_eigen()
    prefix = cmeel_prefix()
    if not cxx or not eigen or not prefix or not (prefix / "include" / "pinocchio").exists():
        print(f"C++ Pinocchio bench skipped: compiler {cxx}, Eigen headers {eigen}, pinocchio headers under {prefix}")
        return None
    flags = [
        "-O3",
        "-DNDEBUG",
        "-std=c++17",
        "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
        "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
        f"-I{prefix / 'include'}",
        f"-I{eigen}",
    ]
    libs = []
    key = hashlib.sha256((CPP + " ".join([cxx, *flags, *libs])).encode()).hexdigest()[:16]
    work = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "bench_pinocchio"
    work.mkdir(parents=True, exist_ok=True)
    exe = work / f"pin_bench_{key}"
    if not exe.exists():
        src = work / f"pin_bench_{key}.cpp"
        src.write_text(CPP)
        cmd = [cxx, *flags, str(src), "-o", str(exe), *libs]
        print("$ " + " ".join(cmd), flush=True)
        t = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            print("C++ Pinocchio bench skipped: the build failed:\n" + res.stderr[-3000:])
            return None
        print(f"  (built in {time.perf_counter() - t:.0f} s)")
    bin_path, model_path = work / "configs.bin", work / "model.txt"
    np.concatenate(qs).astype("<f8").tofile(bin_path)
    model_path.write_text(model_text(model))
    res = subprocess.run(
        [str(exe), str(model_path), TIP, str(bin_path), str(len(qs)), str(repeats), str(calls)],
        capture_output=True,
        text=True,
        check=True,
    )
    out = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if parts[0] == "check":
            assert float(parts[1]) < 1e-12, "C++: computeFrameJacobian left another TCP pose"
            data = model.createData()
            pin.framesForwardKinematics(model, data, qs[0])
            ref = data.oMf[model.getFrameId(TIP)].translation
            got = np.array([float(x) for x in parts[2:5]])
            assert np.allclose(got, ref, atol=1e-9), f"C++ model differs from Python's: {got} vs {ref}"
            continue
        out[parts[0]] = {
            "cpu_ns": float(parts[1]),
            "wall_ns": float(parts[2]),
            "wall_min_ns": float(parts[3]),
            "wall_max_ns": float(parts[4]),
        }
    return out


def target_dir():
    if "CARGO_TARGET_DIR" in os.environ:
        return Path(os.environ["CARGO_TARGET_DIR"])
    res = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode == 0:
        return Path(json.loads(res.stdout)["target_directory"])
    return ROOT / "target"


def run_rust(run_cargo: bool):
    if run_cargo:
        # Many short samples (about 2 ms each instead of criterion's default
        # ~50 ms) so that on a loaded machine the median sample is one that
        # was not preempted; the Pinocchio figures are taken the same way.
        cmd = [
            "cargo",
            "bench",
            "-p",
            "ftc-core",
            "--bench",
            "kinematics",
            "--",
            "^forward",
            "--warm-up-time",
            "1",
            "--measurement-time",
            "2",
            "--sample-size",
            "1000",
        ]
        print("$ " + " ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=ROOT, check=True)
    out = {}
    for name in ("forward", "forward_and_jacobian"):
        est = json.loads((target_dir() / "criterion" / name / "new" / "estimates.json").read_text())
        out[name] = {"median_ns": est["median"]["point_estimate"], "mean_ns": est["mean"]["point_estimate"]}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--no-cargo", action="store_true", help="reuse criterion's last results instead of running the bench"
    )
    ap.add_argument("--samples", type=int, default=301, help="timed samples per figure (median taken)")
    ap.add_argument("--calls", type=int, default=5000, help="calls per sample (C++; Python uses a tenth)")
    ap.add_argument("--out", metavar="JSON", help="write the figures here")
    args = ap.parse_args()

    rust = run_rust(not args.no_cargo)
    model = arm_model()
    qs = configurations(model)
    print(
        f"\nPinocchio {pin.__version__}: {URDF.name} reduced to nq {model.nq} (fingers locked), tip {TIP}; "
        f"{len(qs)} random configurations; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs"
    )
    py = time_python(model, qs, args.samples, max(1, args.calls // 10))
    cpp = time_cpp(model, qs, args.samples, args.calls)

    print(
        "\nns per call: median over short samples by the wall clock (as criterion takes them); "
        "Pinocchio's thread-CPU-time median in brackets"
    )
    print(
        f"{'':22} {'ftc (Rust)':>12} {'Pinocchio C++':>22} {'Pinocchio Python':>22} {'ratio vs C++':>14} {'vs Python':>10}"
    )
    ratios = {}
    for name in ("forward", "forward_and_jacobian"):
        r = rust[name]["median_ns"]
        c = cpp.get(name) if cpp else None
        p = py[name]
        ctext = f"{c['wall_ns']:9.1f} [{c['cpu_ns']:8.1f}]" if c else "—"
        ratios[name] = {"rust_over_cpp": (r / c["wall_ns"]) if c else None, "rust_over_python": r / p["wall_ns"]}
        rc = f"{ratios[name]['rust_over_cpp']:.2f}" if c else "—"
        print(
            f"{name:22} {r:12.1f} {ctext:>22} {p['wall_ns']:9.1f} [{p['cpu_ns']:8.1f}] {rc:>14} "
            f"{ratios[name]['rust_over_python']:10.3f}"
        )
    print("ratio = ftc ns / Pinocchio ns (< 1: ftc is faster)")
    if args.out:
        Path(args.out).write_text(
            json.dumps({"rust": rust, "pinocchio_cpp": cpp, "pinocchio_python": py, "ratios": ratios}, indent=1)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
