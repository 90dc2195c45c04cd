"""The trained locomotion policy as files, and its forward pass for any array namespace.

A locomotion run saves its policy in ``RUN/policy/``:

    policy.safetensors   float32 tensors: ``obs_mean`` [obs], ``obs_std`` [obs] (the
                         running-statistics normaliser), ``layer_<i>/kernel`` [in, out],
                         ``layer_<i>/bias`` [out] (the Brax policy MLP's ``hidden_<i>``)
    policy.json          {"format": "lovon-locomotion-policy", "version": 1, "robot",
                         "activation": "swish", "observation_size", "action_size",
                         "hidden_sizes", "control_dt", "action_scale", "default_pose",
                         "command_low", "command_high", "observation_fields", "sha256":
                         of policy.safetensors}

``observation_fields`` names the observation's parts in order (files without it have
POLICY_FIELDS, what every policy observed before the field existed).

The action is the mode of Brax's tanh-normal policy: ``tanh(loc)``, where ``loc`` is
the first half of the MLP's output. It is written once here against an array
namespace ``xp`` (``numpy`` on the robot, ``jax.numpy`` in the navigation env), so
the sim, the runtime and training run the same arithmetic. This module never
imports jax.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "lovon-locomotion-policy"
VERSION = 1
TENSORS_FILE = "policy.safetensors"
META_FILE = "policy.json"
# The policy observation's parts, in order (envs/locomotion_config's; a test checks that
# they agree): POLICY_FIELDS, or LIN_VEL_FIELD then POLICY_FIELDS. Each is 3 numbers but
# the JOINT_FIELDS, one per actuated joint.
POLICY_FIELDS = ("base_ang_vel", "gravity", "command", "joint_pos", "joint_vel", "last_action")
LIN_VEL_FIELD = "base_lin_vel"
JOINT_FIELDS = ("joint_pos", "joint_vel", "last_action")


def layout_fields(lin_vel: bool) -> tuple[str, ...]:
    """The fields of a blind policy's observation, or of one that sees its linear velocity."""
    return ((LIN_VEL_FIELD,) if lin_vel else ()) + POLICY_FIELDS


def observation_width(fields: tuple[str, ...], num_joints: int) -> int:
    """How many numbers an observation of ``fields`` holds for ``num_joints`` joints."""
    return sum(num_joints if f in JOINT_FIELDS else 3 for f in fields)


class PolicyFileError(ValueError):
    """A policy directory that is missing, corrupt or of another version."""


@dataclass(frozen=True)
class LocomotionPolicy:
    """The policy MLP, its normaliser and the robot facts it was trained with.

    Attributes:
        kernels, biases: per layer, [in, out] and [out] arrays (any namespace).
        obs_mean, obs_std: the observation normaliser.
        meta: the ``policy.json`` fields (robot, control_dt, action_scale, ...).
    """

    kernels: tuple[Any, ...]
    biases: tuple[Any, ...]
    obs_mean: Any
    obs_std: Any
    meta: dict[str, Any]

    @property
    def robot(self) -> str:
        return self.meta["robot"]

    @property
    def action_size(self) -> int:
        return int(self.meta["action_size"])

    @property
    def observation_size(self) -> int:
        return int(self.meta["observation_size"])

    @property
    def observation_fields(self) -> tuple[str, ...]:
        return tuple(self.meta.get("observation_fields", POLICY_FIELDS))

    @property
    def sees_lin_vel(self) -> bool:
        """Was it trained with the base's linear velocity in its observation?"""
        return LIN_VEL_FIELD in self.observation_fields

    def as_arrays(self, asarray) -> "LocomotionPolicy":
        """The same policy with every array converted by ``asarray`` (e.g. jnp.asarray)."""
        return LocomotionPolicy(
            kernels=tuple(asarray(k) for k in self.kernels),
            biases=tuple(asarray(b) for b in self.biases),
            obs_mean=asarray(self.obs_mean),
            obs_std=asarray(self.obs_std),
            meta=self.meta,
        )


def swish(x, xp):
    """x * sigmoid(x), written with tanh so it is stable for large |x|."""
    return x * (0.5 + 0.5 * xp.tanh(0.5 * x))


def policy_action(policy: LocomotionPolicy, obs, xp=np):
    """The deterministic action ``tanh(loc)`` for observations [..., obs] (float32)."""
    hidden = (obs - policy.obs_mean) / policy.obs_std
    last = len(policy.kernels) - 1
    for i, (kernel, bias) in enumerate(zip(policy.kernels, policy.biases)):
        hidden = hidden @ kernel + bias
        if i < last:
            hidden = swish(hidden, xp)
    loc = hidden[..., : policy.action_size]
    return xp.tanh(loc)


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def save_policy(
    directory: str | Path,
    kernels: list[np.ndarray],
    biases: list[np.ndarray],
    obs_mean: np.ndarray,
    obs_std: np.ndarray,
    meta: dict[str, Any],
) -> Path:
    """Writes ``policy.safetensors`` and ``policy.json`` (with the tensors' SHA-256)."""
    from safetensors.numpy import save

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    tensors = {"obs_mean": obs_mean, "obs_std": obs_std}
    for i, (kernel, bias) in enumerate(zip(kernels, biases)):
        tensors[f"layer_{i}/kernel"] = kernel
        tensors[f"layer_{i}/bias"] = bias
    tensors = {k: np.ascontiguousarray(v, np.float32) for k, v in tensors.items()}
    tmp = directory / (TENSORS_FILE + ".tmp")
    tmp.write_bytes(save(tensors))  # save_file would make the file owner-only (0600)
    tmp.replace(directory / TENSORS_FILE)
    full_meta = {
        "format": FORMAT,
        "version": VERSION,
        **meta,
        "observation_size": int(obs_mean.shape[0]),
        "action_size": int(biases[-1].shape[0] // 2),
        "hidden_sizes": [int(b.shape[0]) for b in biases[:-1]],
        "activation": "swish",
        "sha256": file_sha256(directory / TENSORS_FILE),
    }
    (directory / META_FILE).write_text(json.dumps(full_meta, indent=2) + "\n")
    return directory


def load_policy(directory: str | Path) -> LocomotionPolicy:
    """Reads a policy directory (NumPy arrays), checking format, version and checksum.

    Raises:
        PolicyFileError: a missing file, another format or version, a checksum that
            does not match, or tensors whose shapes do not chain.
    """
    from safetensors.numpy import load_file

    directory = Path(directory)
    meta_path, tensors_path = directory / META_FILE, directory / TENSORS_FILE
    for path in (meta_path, tensors_path):
        if not path.is_file():
            raise PolicyFileError(
                f"{path} is missing: a locomotion policy directory holds "
                f"{META_FILE} and {TENSORS_FILE} (train one with `lovon train locomotion`)"
            )
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as e:
        raise PolicyFileError(f"{meta_path} is not valid JSON ({e})") from e
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise PolicyFileError(
            f"{meta_path}: format {meta.get('format')!r} version {meta.get('version')!r}; "
            f"this lovon-jax reads {FORMAT!r} version {VERSION}"
        )
    if file_sha256(tensors_path) != meta.get("sha256"):
        raise PolicyFileError(
            f"{tensors_path} does not match the checksum in {meta_path}: the file is "
            "corrupt or was replaced; export or copy the policy again"
        )
    tensors = load_file(str(tensors_path))
    n_layers = len(meta["hidden_sizes"]) + 1
    try:
        kernels = tuple(tensors[f"layer_{i}/kernel"] for i in range(n_layers))
        biases = tuple(tensors[f"layer_{i}/bias"] for i in range(n_layers))
        obs_mean, obs_std = tensors["obs_mean"], tensors["obs_std"]
    except KeyError as e:
        raise PolicyFileError(f"{tensors_path} lacks tensor {e}") from e
    width = obs_mean.shape[0]
    for kernel, bias in zip(kernels, biases):
        if kernel.shape != (width, bias.shape[0]):
            raise PolicyFileError(f"{tensors_path}: layer shapes do not chain")
        width = bias.shape[0]
    if width != 2 * meta["action_size"]:
        raise PolicyFileError(f"{tensors_path}: output size {width} != 2 x action_size")
    policy = LocomotionPolicy(kernels, biases, obs_mean, obs_std, meta)
    _check_fields(policy, meta_path)
    return policy


def _check_fields(policy: LocomotionPolicy, meta_path: Path) -> None:
    """Raises PolicyFileError unless the observation fields are a known layout of its size."""
    fields = policy.observation_fields
    if fields not in (layout_fields(False), layout_fields(True)):
        raise PolicyFileError(
            f"{meta_path}: observation_fields {list(fields)} is not a layout this lovon-jax "
            f"builds: {list(POLICY_FIELDS)}, optionally after {LIN_VEL_FIELD!r}"
        )
    size = observation_width(fields, policy.action_size)
    if size != policy.observation_size:
        raise PolicyFileError(
            f"{meta_path}: observation_fields {list(fields)} make {size} numbers, "
            f"the tensors take {policy.observation_size}"
        )


def policy_robot(directory: str | Path) -> str | None:
    """The robot a saved policy drives, from its ``policy.json`` alone (no tensors read)."""
    return json.loads((Path(directory) / META_FILE).read_text()).get("robot")


def robot_meta(robot: str) -> dict[str, Any]:
    """The ``policy.json`` robot facts a trainer writes, from the robot's spec."""
    from lovon_jax import robots

    spec = robots.load_spec(robot)
    return {
        "robot": robot,
        "control_dt": spec.control_dt,
        "action_scale": list(spec.action_scale),
        "default_pose": list(spec.default_pose),
        "command_low": list(spec.command_low),
        "command_high": list(spec.command_high),
    }


def save_random_policy(
    directory: str | Path,
    robot: str = "go2",
    seed: int = 0,
    hidden_sizes: tuple[int, ...] = (32, 32),
    gain: float = 1.0,
    lin_vel: bool = False,
) -> Path:
    """An untrained policy in the real format (LeCun-normal kernels x ``gain``, zero
    biases, identity normaliser): for tests and for timing without a trained one.
    ``lin_vel``: one that observes its linear velocity (``EnvConfig.policy_lin_vel``)."""
    fields = layout_fields(lin_vel)
    meta = {**robot_meta(robot), "observation_fields": list(fields)}
    rng = np.random.default_rng(seed)
    nu = len(meta["default_pose"])
    sizes = [observation_width(fields, nu), *hidden_sizes, 2 * nu]
    kernels = [gain * rng.normal(size=(a, b)) / np.sqrt(a) for a, b in zip(sizes[:-1], sizes[1:])]
    biases = [np.zeros(b) for b in sizes[1:]]
    return save_policy(directory, kernels, biases, np.zeros(sizes[0]), np.ones(sizes[0]), meta)
