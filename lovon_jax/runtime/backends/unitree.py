"""The ``unitree`` back-end: unitree_sdk2py's high-level clients.

Follows the SDK's documented API (its examples): ``ChannelFactoryInitialize(0[,
network_interface])``; for Go2 ``unitree_sdk2py.go2.sport.sport_client.SportClient``
and for B2 ``unitree_sdk2py.b2.sport.sport_client.SportClient``, each with
``SetTimeout``, ``Init``, ``Move(vx, vy, vyaw)`` and ``StopMove()``; for H1-2 the
humanoid ``unitree_sdk2py.h1.loco.h1_loco_client.LocoClient`` (same
``Move``/``StopMove``). Frames: Go2's ``go2.video.video_client.VideoClient`` and
B2's ``b2.front_video.front_video_client.FrontVideoClient``
(``GetImageSample() -> (code, JPEG bytes)``); the H1-2 has no SDK video client:
give ``--camera device:N`` (its head camera). Falls: the robot's state topic
(``ChannelSubscriber``), the sport mode state for Go2 and B2 and the humanoid's low
state for the H1-2; a base whose IMU roll and pitch lean it beyond the sim's tilt limit
sets ``fallen``, which ends ``lovon run``.
"""

from __future__ import annotations

import importlib
import math
import time

import numpy as np

from lovon_jax.runtime.backends.base import BackendUnavailable

MOTION_CLIENTS = {
    "go2": ("unitree_sdk2py.go2.sport.sport_client", "SportClient"),
    "b2": ("unitree_sdk2py.b2.sport.sport_client", "SportClient"),
    "h1_2": ("unitree_sdk2py.h1.loco.h1_loco_client", "LocoClient"),
}
VIDEO_CLIENTS = {
    "go2": ("unitree_sdk2py.go2.video.video_client", "VideoClient"),
    "b2": ("unitree_sdk2py.b2.front_video.front_video_client", "FrontVideoClient"),
}
# The state topic and its message type (module, class) per robot; each carries imu_state.rpy.
STATE_TOPICS = {
    "go2": ("rt/sportmodestate", "unitree_sdk2py.idl.unitree_go.msg.dds_", "SportModeState_"),
    "b2": ("rt/sportmodestate", "unitree_sdk2py.idl.unitree_go.msg.dds_", "SportModeState_"),
    "h1_2": ("rt/lowstate", "unitree_sdk2py.idl.unitree_hg.msg.dds_", "LowState_"),
}
CHANNEL_MODULE = "unitree_sdk2py.core.channel"
MAX_TILT_DEG = 60.0  # the training env's fall limit (EnvConfig.max_tilt_deg), which the sim uses too


def tilted(rpy, max_tilt_deg: float = MAX_TILT_DEG) -> bool:
    """Whether a base at roll, pitch, yaw ``rpy`` (rad) leans more than ``max_tilt_deg``
    from upright: the cosine of the angle between its z axis and the world's is
    cos(roll) cos(pitch)."""
    return math.cos(float(rpy[0])) * math.cos(float(rpy[1])) < math.cos(math.radians(max_tilt_deg))


def _load(module: str, name: str):
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as err:
        raise BackendUnavailable(
            "the unitree back-end needs unitree_sdk2py: install it from "
            "https://github.com/unitreerobotics/unitree_sdk2_python (pip install -e .)"
        ) from err


class SdkVideoCamera:
    """Frames from a Unitree video client (JPEG samples decoded by OpenCV)."""

    def __init__(self, client):
        import cv2

        self._cv2 = cv2
        self.client = client

    def read(self) -> np.ndarray | None:
        code, data = self.client.GetImageSample()
        if code != 0 or not data:
            return None
        image = self._cv2.imdecode(np.frombuffer(bytes(data), np.uint8), self._cv2.IMREAD_COLOR)
        return None if image is None else self._cv2.cvtColor(image, self._cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        pass


class UnitreeBackend:
    """Velocity commands through the SDK's sport (Go2, B2) or loco (H1-2) client;
    ``fallen`` latches once a state message shows the base tilted over."""

    name = "unitree"

    def __init__(self, robot: str, network_interface: str | None = None, timeout_s: float = 10.0):
        if robot not in MOTION_CLIENTS:
            raise ValueError(f"the unitree back-end drives {', '.join(MOTION_CLIENTS)}, not {robot!r}")
        initialize = _load(CHANNEL_MODULE, "ChannelFactoryInitialize")
        if network_interface:
            initialize(0, network_interface)
        else:
            initialize(0)
        self.robot = robot
        self.client = _load(*MOTION_CLIENTS[robot])()
        self.client.SetTimeout(timeout_s)
        self.client.Init()
        self._video = None
        if robot in VIDEO_CLIENTS:
            self._video = _load(*VIDEO_CLIENTS[robot])()
            self._video.SetTimeout(3.0)
            self._video.Init()
        self.fallen = False
        topic, module, message = STATE_TOPICS[robot]
        self._state = _load(CHANNEL_MODULE, "ChannelSubscriber")(topic, _load(module, message))
        self._state.Init(self._on_state, 10)
        self._start = time.monotonic()
        self._closed = False

    def _on_state(self, message) -> None:
        """The SDK's callback (its own thread): a fall stays reported."""
        if tilted(message.imu_state.rpy):
            self.fallen = True

    def send(self, command: np.ndarray) -> None:
        vx, vy, wz = (float(v) for v in command)
        self.client.Move(vx, vy, wz)

    def stop(self) -> None:
        self.client.StopMove()

    def wait(self, dt: float) -> None:
        time.sleep(dt)

    def now(self) -> float:
        return time.monotonic() - self._start

    def camera(self) -> SdkVideoCamera | None:
        return None if self._video is None else SdkVideoCamera(self._video)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.stop()
            self._state.Close()
