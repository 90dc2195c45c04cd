"""The robot back-ends through one interface, and the detectors.

rclpy and unitree_sdk2py do not install on these machines, so their adapters are
tested against small IN-PROCESS STAND-INS of those libraries' documented APIs
(``rclpy.init/ok/create_node/shutdown``, ``node.create_publisher(Twist, topic,
depth).publish``; ``ChannelFactoryInitialize``, ``SportClient``/``LocoClient``
``SetTimeout/Init/Move/StopMove``, ``VideoClient.GetImageSample``), installed into
``sys.modules`` by the fixtures below; they record the calls. The sim back-end is
the real MuJoCo robot on the CPU; the log back-end is real.

The claims: every back-end takes the same calls (send, wait, now, stop, camera,
close) and passes the command through unchanged; a missing library is a clear
BackendUnavailable; the colour detector finds class-coloured objects in real
pixels as the projection detector does from geometry; sanitize drops NaN and
out-of-range detections; the YOLO adapter's box choice and its missing-library
message.
"""

from __future__ import annotations

import io
import sys
import types

import cv2
import numpy as np
import pytest

from lovon_jax.perception import detectors
from lovon_jax.runtime.backends import BackendUnavailable, LogBackend, make_backend
from lovon_jax.runtime.backends.sim import SceneObject, task_scene
from lovon_jax.runtime.locomotion_policy import load_policy
from lovon_jax.vocab import load_vocabulary
from runtime_helpers import write_policy

NAMES = load_vocabulary().class_names
COMMAND = np.array([0.4, -0.1, 0.25], np.float32)


# --- stand-ins of the libraries that cannot be installed here -------------------------


class _Vector3:
    def __init__(self):
        self.x = self.y = self.z = 0.0


class StandinTwist:
    """Stand-in of geometry_msgs.msg.Twist (linear and angular Vector3)."""

    def __init__(self):
        self.linear, self.angular = _Vector3(), _Vector3()


class StandinPublisher:
    def __init__(self, msg_type, topic, depth):
        self.msg_type, self.topic, self.depth, self.published = msg_type, topic, depth, []

    def publish(self, msg) -> None:
        assert isinstance(msg, self.msg_type)
        self.published.append((msg.linear.x, msg.linear.y, msg.angular.z))


class StandinNode:
    def __init__(self, name):
        self.name, self.publishers, self.destroyed = name, [], False

    def create_publisher(self, msg_type, topic, depth):
        self.publishers.append(StandinPublisher(msg_type, topic, depth))
        return self.publishers[-1]

    def destroy_node(self) -> None:
        self.destroyed = True


@pytest.fixture
def standin_rclpy(monkeypatch):
    """Stand-in modules ``rclpy`` and ``geometry_msgs.msg`` (recording calls)."""
    rclpy = types.ModuleType("rclpy")
    rclpy.calls, rclpy.nodes, rclpy._ok = [], [], False
    rclpy.ok = lambda: rclpy._ok
    rclpy.init = lambda: (rclpy.calls.append("init"), setattr(rclpy, "_ok", True))
    rclpy.shutdown = lambda: (rclpy.calls.append("shutdown"), setattr(rclpy, "_ok", False))
    rclpy.create_node = lambda name: rclpy.nodes.append(StandinNode(name)) or rclpy.nodes[-1]
    geometry_msgs, msg = types.ModuleType("geometry_msgs"), types.ModuleType("geometry_msgs.msg")
    msg.Twist, geometry_msgs.msg = StandinTwist, msg
    monkeypatch.setitem(sys.modules, "rclpy", rclpy)
    monkeypatch.setitem(sys.modules, "geometry_msgs", geometry_msgs)
    monkeypatch.setitem(sys.modules, "geometry_msgs.msg", msg)
    return rclpy


class StandinClient:
    """Stand-in of unitree_sdk2py's SportClient / LocoClient / video clients."""

    instances: list = []

    def __init__(self):
        self.calls = []
        StandinClient.instances.append(self)

    def SetTimeout(self, seconds):
        self.calls.append(("SetTimeout", seconds))

    def Init(self):
        self.calls.append(("Init",))

    def Move(self, vx, vy, vyaw):
        self.calls.append(("Move", vx, vy, vyaw))
        return 0

    def StopMove(self):
        self.calls.append(("StopMove",))
        return 0

    def GetImageSample(self):
        frame = np.zeros((24, 32, 3), np.uint8)
        frame[:, :16] = (0, 0, 255)  # BGR red on the left
        return 0, list(cv2.imencode(".jpg", frame)[1].tobytes())


class StandinSubscriber:
    """Stand-in of unitree_sdk2py's ChannelSubscriber: keeps the topic and the handler."""

    instances: list = []

    def __init__(self, topic, message_type):
        self.topic, self.message_type, self.handler, self.closed = topic, message_type, None, False
        StandinSubscriber.instances.append(self)

    def Init(self, handler, queue_length):
        self.handler = handler

    def Close(self):
        self.closed = True


@pytest.fixture
def standin_unitree(monkeypatch):
    """Stand-in ``unitree_sdk2py`` modules with the documented import paths."""
    StandinClient.instances, StandinSubscriber.instances = [], []
    initialised = []
    modules = {
        "unitree_sdk2py": {}, "unitree_sdk2py.core": {},
        "unitree_sdk2py.core.channel": {"ChannelFactoryInitialize": lambda *a: initialised.append(a),
                                        "ChannelSubscriber": StandinSubscriber},
        "unitree_sdk2py.idl.unitree_go.msg.dds_": {"SportModeState_": "unitree_go SportModeState_"},
        "unitree_sdk2py.idl.unitree_hg.msg.dds_": {"LowState_": "unitree_hg LowState_"},
        "unitree_sdk2py.go2.sport.sport_client": {"SportClient": type("SportClient", (StandinClient,), {})},
        "unitree_sdk2py.b2.sport.sport_client": {"SportClient": type("SportClient", (StandinClient,), {})},
        "unitree_sdk2py.h1.loco.h1_loco_client": {"LocoClient": type("LocoClient", (StandinClient,), {})},
        "unitree_sdk2py.go2.video.video_client": {"VideoClient": type("VideoClient", (StandinClient,), {})},
        "unitree_sdk2py.b2.front_video.front_video_client":
            {"FrontVideoClient": type("FrontVideoClient", (StandinClient,), {})},
    }  # fmt: skip
    for name, attributes in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    return initialised


# --- conformance ------------------------------------------------------------------------


def _sent(backend) -> list[tuple[float, float, float]]:
    """What reached the robot side, per back-end, as (vx, vy, wz) rows."""
    if backend.name == "log":
        return [c[1:] for c in backend.commands]
    if backend.name == "ros2":
        return backend.publisher.published
    if backend.name == "unitree":
        return [c[1:] if c[0] == "Move" else (0.0, 0.0, 0.0)
                for c in backend.client.calls if c[0] in ("Move", "StopMove")]  # fmt: skip
    return [tuple(backend.robot.state().command)]


@pytest.mark.parametrize("name, robot", [("log", "go2"), ("ros2", "go2"), ("unitree", "go2"),
                                         ("unitree", "b2"), ("unitree", "h1_2"), ("sim", "go2")])  # fmt: skip
def test_every_backend_takes_the_same_calls(name, robot, standin_rclpy, standin_unitree, tmp_path) -> None:
    options = {"stream": io.StringIO()} if name == "log" else {}
    if name == "sim":
        options = {"policy": load_policy(write_policy(tmp_path / "p", robot)),
                   "scene": task_scene(["chair"], NAMES)}  # fmt: skip
    backend = make_backend(name, robot, **options)
    start = backend.now()
    backend.send(COMMAND)
    sent = _sent(backend)[-1]
    assert np.allclose(sent, COMMAND, atol=1e-6), sent
    backend.wait(0.1)
    backend.wait(0.1) if name in ("log", "sim") else None  # real back-ends sleep
    assert backend.now() >= start
    backend.stop()
    assert np.allclose(_sent(backend)[-1], 0.0)
    camera = backend.camera()
    assert camera is None or hasattr(camera, "read")
    backend.close()
    if name == "log":
        assert backend.now() == pytest.approx(0.2)  # a virtual clock
        assert "vx=+0.400" in options["stream"].getvalue()
    if name == "ros2":
        assert backend.publisher.topic == "cmd_vel" and backend.node.destroyed
        assert standin_rclpy.calls == ["init", "shutdown"]
    if name == "unitree":
        assert ("SetTimeout", 10.0) in backend.client.calls and ("Init",) in backend.client.calls
        assert standin_unitree == [(0,)]
        assert (camera is None) == (robot == "h1_2")  # the H1-2 has no SDK video client
    if name == "sim":
        assert backend.now() == pytest.approx(0.2) and not backend.fallen


@pytest.mark.parametrize("robot, topic", [("go2", "rt/sportmodestate"), ("b2", "rt/sportmodestate"),
                                          ("h1_2", "rt/lowstate")])  # fmt: skip
def test_unitree_reports_a_fall_from_the_imu(standin_unitree, robot, topic) -> None:
    """Roll and pitch past the sim's 60 degree tilt set ``fallen``, and it stays set."""
    backend = make_backend("unitree", robot)
    (subscriber,) = StandinSubscriber.instances
    assert subscriber.topic == topic

    def state(roll, pitch):
        return types.SimpleNamespace(imu_state=types.SimpleNamespace(rpy=[roll, pitch, 2.5]))

    subscriber.handler(state(0.7, -0.7))  # 54 degrees from upright (cos 0.7 squared = 0.585)
    assert not backend.fallen
    subscriber.handler(state(1.2, 0.0))  # 69 degrees: over
    subscriber.handler(state(0.0, 0.0))  # a message after the fall does not clear it
    assert backend.fallen
    backend.close()
    assert subscriber.closed


def test_unitree_video_frames_are_decoded(standin_unitree) -> None:
    frame = make_backend("unitree", "go2", network_interface="eth0").camera().read()
    assert frame.shape == (24, 32, 3) and frame[12, 4, 0] > 200 and frame[12, 4, 2] < 60  # RGB
    assert standin_unitree == [(0, "eth0")]


def test_missing_libraries_are_clear_errors() -> None:
    for name in ("ros2", "unitree"):
        assert not any(m.split(".")[0] in ("rclpy", "unitree_sdk2py") for m in sys.modules)
        with pytest.raises(BackendUnavailable, match="rclpy|unitree_sdk2py"):
            make_backend(name, "go2")
    with pytest.raises(ValueError, match="unknown back-end"):
        make_backend("carrier-pigeon", "go2")
    with pytest.raises(BackendUnavailable, match="locomotion policy"):
        make_backend("sim", "go2", policy=None)


def test_log_backend_prints_each_command() -> None:
    stream = io.StringIO()
    backend = LogBackend(stream)
    backend.send(COMMAND)
    backend.stop()
    lines = stream.getvalue().splitlines()
    assert lines[0].split()[2:] == ["cmd", "vx=+0.400", "vy=-0.100", "wz=+0.250"]
    assert "stop" in lines[1]


# --- detectors --------------------------------------------------------------------------


def _painted(boxes, shape=(90, 160)) -> np.ndarray:
    """A grey frame with class-coloured rectangles (shaded, as lighting would)."""
    frame = np.full((*shape, 3), 90, np.uint8)
    for cls, (x0, y0, x1, y1), shade in boxes:
        frame[y0:y1, x0:x1] = np.round(np.array(detectors.class_color(cls)) * 255 * shade)
    return frame


def test_color_detector_finds_the_target_only() -> None:
    chair, person = NAMES.index("chair"), NAMES.index("person")
    frame = _painted([(chair, (20, 30, 60, 80), 0.6), (person, (100, 10, 140, 60), 1.0)])
    detector = detectors.ColorDetector(len(NAMES))
    found = detector.detect(frame, chair)
    assert found.cls == chair and found.conf == pytest.approx(1.0)
    assert (found.cx, found.cy, found.w, found.h) == pytest.approx((40 / 160, 55 / 90, 40 / 160, 50 / 90))
    assert detector.detect(frame, person).cx == pytest.approx(120 / 160)
    assert detector.detect(frame, NAMES.index("cup")).is_null
    assert detectors.min_hue_gap(len(NAMES)) > 2.5  # distinct hues for all 80 classes


def test_sanitize_drops_nan_and_out_of_range() -> None:
    good = detectors.Detection(3, 0.8, 0.5, 0.5, 0.2, 0.3)
    assert detectors.sanitize(good, 80) == (good, False)
    assert detectors.sanitize(detectors.NULL, 80) == (detectors.NULL, False)
    for bad in ((3, np.nan, 0.5, 0.5, 0.2, 0.3), (3, 0.8, np.inf, 0.5, 0.2, 0.3),
                (3, 0.8, 0.5, 0.5, 1.7, 0.3), (80, 0.8, 0.5, 0.5, 0.2, 0.3), (2.5, 1, 1, 1, 1, 1),
                "garbage", None):  # fmt: skip
        assert detectors.sanitize(bad, 80) == (detectors.NULL, True)


def test_yolo_adapter_picks_the_targets_best_box() -> None:
    names = {0: "person", 56: "chair"}
    xywhn = np.array([[0.2, 0.5, 0.1, 0.3], [0.6, 0.4, 0.2, 0.5], [0.8, 0.5, 0.1, 0.1]])
    found = detectors.best_box(xywhn, np.array([0.5, 0.9, 0.95]), np.array([56, 56, 0]), names, "chair", 7)
    assert found == detectors.Detection(7, 0.9, 0.6, 0.4, 0.2, 0.5)
    assert detectors.best_box(xywhn, np.ones(3), np.zeros(3), names, "chair", 7).is_null
    with pytest.raises(ValueError, match="ultralytics|weights"):
        detectors.YoloDetector("/nonexistent.pt", NAMES)


def test_projection_detector_projects_a_box_ahead() -> None:
    obj = SceneObject("chair", 5, (3.0, 0.0), (0.45, 0.45, 0.9))
    # A camera at 0.45 m height looking along +x: MuJoCo cameras look down -z, so
    # the camera's x axis is world -y, y is world +z and z is world -x.
    xmat = np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float).ravel()
    scene = lambda: ([detectors.ProjectedObject(5, obj.corners())], np.array([0, 0, 0.45]), xmat, 90.0, 160, 90)
    found = detectors.ProjectionDetector(scene).detect(None, 5)
    assert found.cx == pytest.approx(0.5) and found.cy == pytest.approx(0.5, abs=0.01)
    f = 45 / np.tan(np.radians(45))  # pixels
    assert found.h == pytest.approx(f * 0.9 / 2.775 / 90, rel=0.05)  # near face at 2.775 m
    assert detectors.ProjectionDetector(scene).detect(None, 6).is_null
    assert detectors.ProjectionDetector(scene, max_range=2.0).detect(None, 5).is_null
