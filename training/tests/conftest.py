import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
# tests/cargo_artifacts.py: the workspace executables, built the way the ROS tests build them.
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
