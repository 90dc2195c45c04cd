"""``lovon export RUN --out BUNDLE``: a trained run as a runtime bundle.

RUN is a language stage directory or a pipeline RUN_DIR holding ``language/``,
``locomotion/`` and, once fine-tuned, ``navigation/`` (its L2MM replaces the
pretrained one). The locomotion policy comes from the pipeline's
``locomotion/policy/``, else from the policy shipped with the robot
(``robots/<robot>/policy/``); without either the bundle has no policy, and only
the ``sim`` back-end needs one. With ``--onnx`` the bundle also holds the models
as ONNX (:mod:`lovon_jax.onnx_export`, extra ``onnx``). The bundle format is
:mod:`lovon_jax.runtime.bundle`; the export is loaded back and checked (the ONNX
models in ONNX Runtime too) before this returns.

Reading a run needs the trainer's checkpoint code, so this module imports
``lovon_jax.train`` inside its functions (the runtime never imports this module).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
from pathlib import Path
from typing import Any

import numpy as np

import lovon_jax
from lovon_jax.runtime import bundle as bundle_lib
from lovon_jax.runtime import locomotion_policy
from lovon_jax.runtime.numpy_models import EncoderShape

NAVIGATION_STAGE = "navigation"


@dataclasses.dataclass(frozen=True)
class RunParts:
    """Where each part of a bundle comes from.

    Attributes:
        language: The language stage directory (tokenizer, classes, IOE, L2MM).
        navigation: The fine-tuning stage directory (its L2MM is preferred), or None.
        policy: A locomotion policy directory, or None.
        robot: The robot's name, or None.
    """

    language: Path
    navigation: Path | None
    policy: Path | None
    robot: str | None


def _stage_of(directory: Path) -> str | None:
    config = directory / "config.json"
    if not config.is_file():
        return None
    try:
        return json.loads(config.read_text()).get("stage")
    except (json.JSONDecodeError, AttributeError):
        return None


def _shipped_policy(robot: str) -> Path | None:
    from lovon_jax import robots

    directory = robots.robot_dir(robot) / "policy"
    return directory if (directory / locomotion_policy.META_FILE).is_file() else None


def find_parts(run: str | Path, robot: str | None = None) -> RunParts:
    """Finds a run's stages and the locomotion policy.

    Args:
        run: A language stage directory or a pipeline RUN_DIR.
        robot: The robot (``--robot``); default: the policy's robot.

    Raises:
        FileNotFoundError: No finished language stage.
        ValueError: The run's policy is for another robot than ``robot``.
    """
    from lovon_jax.train.pretrain import find_language_dir

    run = Path(run)
    language = find_language_dir(run)
    navigation = run / NAVIGATION_STAGE
    navigation = navigation if _stage_of(navigation) == NAVIGATION_STAGE else None
    if navigation is not None and not (navigation / "best").exists():
        navigation = None  # not finished: the pretrained L2MM is used
    policy = run / "locomotion" / "policy"
    policy = policy if (policy / locomotion_policy.META_FILE).is_file() else None
    if policy is not None:
        policy_robot = locomotion_policy.policy_robot(policy)
        if robot is not None and policy_robot != robot:
            raise ValueError(
                f"{policy} is a {policy_robot!r} policy but --robot is {robot!r}"
            )
        robot = robot or policy_robot
    elif robot is not None:
        policy = _shipped_policy(robot)
    return RunParts(language, navigation, policy, robot)


def _navigation_l2mm(directory: Path) -> dict[str, Any]:
    """The fine-tuned L2MM params of a navigation stage (``best/``)."""
    from lovon_jax.train import checkpoint

    params = checkpoint.load_params(directory / "best")
    params = params.get("l2mm", params) if isinstance(params, dict) else params
    return params.get("params", params)


def _to_numpy(tree: Any) -> Any:
    if isinstance(tree, dict):
        return {k: _to_numpy(v) for k, v in tree.items()}
    return np.asarray(tree, np.float32)


def _onnx_models(models: Any, l2mm: Any, ioe: Any, policy: Path | None) -> dict[str, bytes]:
    """The bundle's ONNX models (:data:`lovon_jax.runtime.bundle.ONNX_FILES` keys)."""
    from lovon_jax import onnx_export

    out = {
        "l2mm": onnx_export.l2mm_onnx(models.l2mm, l2mm),
        "ioe": onnx_export.ioe_onnx(models.ioe, ioe),
    }
    if policy is not None:
        loaded = locomotion_policy.load_policy(policy)
        out["locomotion_policy"] = onnx_export.policy_onnx(loaded)
    return out


def export_run(
    run: str | Path,
    out: str | Path,
    robot: str | None = None,
    policy: str | Path | None = None,
    onnx: bool = False,
    weights: str = "float32",
) -> dict[str, Any]:
    """Exports a run to a bundle and loads it back.

    Args:
        run: A language stage directory or a pipeline RUN_DIR.
        out: The bundle directory.
        robot: The robot (``--robot``): picks the shipped policy and the spec.
        policy: A locomotion policy directory to bundle instead (``--policy``).
        onnx: Also write the models as ONNX (``--onnx``, :mod:`lovon_jax.onnx_export`).
        weights: How the L2MM's and the IOE's tensors are stored (``--weights``,
            :data:`lovon_jax.runtime.bundle.WEIGHTS`): float16 halves the file.

    Returns:
        A summary: the bundle's path, its manifest's source and robot, the
        parameter counts, whether a policy is included and the ONNX files written.

    Raises:
        FileNotFoundError: No finished language stage in ``run``.
        ValueError: An unknown robot, a policy for another robot, unknown ``weights``.
        ImportError: ``onnx`` without the ``onnx`` extra installed.
    """
    from lovon_jax import robots
    from lovon_jax.train.pretrain import load_language_run

    parts = find_parts(run, robot)
    if policy is not None:
        policy_robot = locomotion_policy.load_policy(policy).robot
        if robot is not None and policy_robot != robot:
            raise ValueError(f"{policy} is a {policy_robot!r} policy but --robot is {robot!r}")
        parts = dataclasses.replace(parts, policy=Path(policy), robot=parts.robot or policy_robot)
    language = load_language_run(parts.language)
    l2mm = language.params["l2mm"]
    if parts.navigation is not None:
        l2mm = _navigation_l2mm(parts.navigation)
    stored = json.loads((parts.language / "config.json").read_text())
    nav_config = None
    if parts.navigation is not None:
        nav_config = json.loads((parts.navigation / "config.json").read_text()).get("config")
    spec = robots.load_spec(parts.robot).to_dict() if parts.robot else None
    shapes = [
        EncoderShape.from_config(dataclasses.asdict(c))
        for c in (language.config.l2mm, language.config.ioe)
    ]
    l2mm, ioe = _to_numpy(l2mm), _to_numpy(language.params["ioe"])
    onnx_models = _onnx_models(language.models, l2mm, ioe, parts.policy) if onnx else None
    source = {
        "language": str(parts.language.resolve()),
        "l2mm": str((parts.navigation or parts.language).resolve()),
        "locomotion_policy": str(parts.policy.resolve()) if parts.policy else None,
    }
    bundle_lib.write_bundle(
        out,
        l2mm_params=l2mm,
        ioe_params=ioe,
        l2mm_shape=shapes[0],
        ioe_shape=shapes[1],
        tokenizer=language.tokenizer,
        vocab=language.vocab,
        config={"language": stored.get("config"), "navigation": nav_config},
        robot_spec=spec,
        policy_dir=parts.policy,
        source=source,
        lovon_jax_version=lovon_jax.__version__,
        created_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        onnx=onnx_models,
        weights=weights,
    )
    loaded = bundle_lib.load_bundle(out)
    if onnx:
        from lovon_jax.runtime import onnx_models

        onnx_models.language_runtime(loaded)  # the sessions load
        if loaded.policy is not None:
            onnx_models.load_policy(loaded)
    count = lambda tree: sum(a.size for a in bundle_lib.flatten_params(tree).values())
    return {
        "bundle": str(Path(out)),
        "robot": loaded.robot,
        "l2mm_from": "navigation" if parts.navigation else "language",
        "l2mm_params": int(count(loaded.l2mm_params)),
        "ioe_params": int(count(loaded.ioe_params)),
        "locomotion_policy": loaded.policy is not None,
        "classes": len(loaded.classes),
        "weights": weights,
        "onnx": sorted(loaded.manifest.get("onnx", {}).values()),
        "source": source,
    }
