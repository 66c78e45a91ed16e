import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scaleout"))
# tests/cargo_artifacts.py (the ftc binary for the in-process reference), tests/build_products.py.
sys.path.insert(0, str(ROOT / "tests"))
