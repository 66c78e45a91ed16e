"""The trainer's optional ROS 2 side (`ppo.py --ros`): training progress on a latched topic, and a
SwapPolicy client that offers each new best policy to a running `/ppo_policy`. rclpy is imported only
when a bridge is built."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np


class RosBridge:
    """Progress publisher and SwapPolicy client; only built with --ros."""

    def __init__(self, args):
        """`args`: the trainer's `ppo.Args` (its `ros_progress_topic` and `ros_swap_service`)."""
        import rclpy

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("ftc_trainer")
        try:
            from ftc_interfaces.msg import TrainingProgress

            self.msg_type, self.typed = TrainingProgress, True
        except ImportError:
            from std_msgs.msg import String

            self.msg_type, self.typed = String, False
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        # Latched: a dashboard (or test) that joins late still gets the latest progress.
        latched = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        self.pub = self.node.create_publisher(self.msg_type, args.ros_progress_topic, latched)
        try:
            from ftc_interfaces.srv import SwapPolicy

            self.swap_client = self.node.create_client(SwapPolicy, args.ros_swap_service)
            self.swap_type = SwapPolicy
        except ImportError:
            self.swap_client = None
        self.log = self.node.get_logger()

    def publish(self, row: dict) -> None:
        m = self.msg_type()
        if self.typed:
            m.iteration, m.env_steps = int(row["iteration"]), int(row["global_step"])
            m.mean_return = float(np.nan_to_num(row["episode/return"]))
            m.success_rate = float(np.nan_to_num(row["episode/success_rate"]))
            m.wall_time_s = float(row["time/wall_s"])
        else:
            m.data = json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()})
        self.pub.publish(m)

    def swap(self, path: Path) -> None:
        if self.swap_client is None or not self.swap_client.wait_for_service(timeout_sec=0.2):
            self.log.info(f"no swap service; not offering {path}")
            return
        fut = self.swap_client.call_async(self.swap_type.Request(path=str(path)))
        self.rclpy.spin_until_future_complete(self.node, fut, timeout_sec=2.0)
        r = fut.result()
        self.log.info(f"swap_policy({path}): {getattr(r, 'success', None)} {getattr(r, 'message', 'timed out')}")

    def close(self) -> None:
        # A run may end within a second of its first progress: let a subscriber that is still
        # being discovered match (2 s at most) and acknowledge the latest progress before exit.
        deadline = time.monotonic() + 2.0
        while self.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
        from rclpy.duration import Duration

        self.pub.wait_for_all_acked(Duration(seconds=2))
        self.node.destroy_node()
        self.rclpy.shutdown()
