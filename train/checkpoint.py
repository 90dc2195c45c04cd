"""Orbax checkpoints: one per epoch (the resume point) and the final parameters.

Orbax writes each checkpoint into a temporary directory and renames it when it is
complete, so a run killed while saving leaves the previous checkpoint intact.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import orbax.checkpoint as ocp

from lovon_jax.config import ConfigError


def manager(directory: Path, max_to_keep: int = 2) -> ocp.CheckpointManager:
    options = ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True)
    return ocp.CheckpointManager(Path(directory).absolute(), options=options)


def save(checkpoints: ocp.CheckpointManager, step: int, tree: Any) -> None:
    checkpoints.save(step, args=ocp.args.StandardSave(tree))
    checkpoints.wait_until_finished()


def restore(checkpoints: ocp.CheckpointManager, target: Any) -> Any:
    """Restores the latest checkpoint into the structure (and shardings) of target."""
    step = checkpoints.latest_step()
    return checkpoints.restore(step, args=ocp.args.StandardRestore(target))


def save_params(path: Path, params: Any) -> None:
    checkpointer = ocp.StandardCheckpointer()
    checkpointer.save(Path(path).absolute(), params, force=True)
    checkpointer.wait_until_finished()


def load_params(path: Path) -> Any:
    path = Path(path).absolute()
    if not path.exists():
        raise FileNotFoundError(f"{path}: no parameters saved here")
    return ocp.StandardCheckpointer().restore(path)


def claim_run_dir(out: Path, record: dict, what: str) -> bool:
    """Writes ``out/config.json``, or checks that the run already there has this record.

    Args:
        out: the run directory.
        record: JSON-able, with a ``"stage"`` key.
        what: what may differ, for the error (e.g. "robot or config").

    Returns:
        True when the directory was new (the caller writes its other files).

    Raises:
        ConfigError: ``out`` holds a run with another record (resuming it would mix two).
    """
    path = out / "config.json"
    record = json.loads(json.dumps(record))
    if path.exists():
        if json.loads(path.read_text()) != record:
            raise ConfigError(
                f"{out} holds a {record['stage']} run with another {what}; resume it with "
                "the same preset and flags, or choose a new --out"
            )
        return False
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, sort_keys=True))
    return True
