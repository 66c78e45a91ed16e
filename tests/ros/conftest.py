"""Fixtures of the ROS 2 integration tests; they live in ros_harness.py (see its docstring)."""

from ros_harness import domain_id, probe, rust_binaries, rust_node

__all__ = ["domain_id", "probe", "rust_binaries", "rust_node"]
