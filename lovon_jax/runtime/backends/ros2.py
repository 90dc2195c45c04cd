"""The ``ros2`` back-end: ``geometry_msgs/Twist`` on a ``cmd_vel`` topic (rclpy).

Follows rclpy's documented API: ``rclpy.init()``, ``rclpy.create_node(name)``,
``node.create_publisher(Twist, topic, qos_depth)``, ``publisher.publish(msg)``,
``node.destroy_node()``, ``rclpy.shutdown()``. rclpy comes with a ROS 2
install (``source /opt/ros/<distro>/setup.bash``), not from pip.
"""

from __future__ import annotations

import time

import numpy as np

from lovon_jax.runtime.backends.base import BackendUnavailable


def _import_ros():
    try:
        import rclpy
        from geometry_msgs.msg import Twist
    except ImportError as err:
        raise BackendUnavailable(
            "the ros2 back-end needs rclpy and geometry_msgs: source your ROS 2 "
            "install (source /opt/ros/<distro>/setup.bash) before `lovon run`"
        ) from err
    return rclpy, Twist


class Ros2Backend:
    """Publishes each command as a Twist (linear.x, linear.y, angular.z)."""

    name = "ros2"

    def __init__(self, topic: str = "cmd_vel", node_name: str = "lovon", qos_depth: int = 10):
        self._rclpy, self._twist = _import_ros()
        self._owns_context = not self._rclpy.ok()
        if self._owns_context:
            self._rclpy.init()
        self.node = self._rclpy.create_node(node_name)
        self.publisher = self.node.create_publisher(self._twist, topic, qos_depth)
        self._start = time.monotonic()
        self._closed = False

    def send(self, command: np.ndarray) -> None:
        vx, vy, wz = (float(v) for v in command)
        msg = self._twist()
        msg.linear.x, msg.linear.y, msg.linear.z = vx, vy, 0.0
        msg.angular.x, msg.angular.y, msg.angular.z = 0.0, 0.0, wz
        self.publisher.publish(msg)

    def stop(self) -> None:
        self.send(np.zeros(3))

    def wait(self, dt: float) -> None:
        time.sleep(dt)

    def now(self) -> float:
        return time.monotonic() - self._start

    def camera(self) -> None:
        return None  # frames come from --camera device:N or video:PATH

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.stop()
        self.node.destroy_node()
        if self._owns_context:
            self._rclpy.shutdown()
