"""Orbax checkpoints: one per epoch (the resume point) and the final parameters.

Orbax writes each checkpoint into a temporary directory and renames it when it is
complete, so a run killed while saving leaves the previous checkpoint intact.

With several processes (``train/distributed.py``) each call here is one process's
own: Orbax is told that this process alone reads or writes the directory (no
barriers with the others), so process 0 writes the run's checkpoints and every
process can read an input run from its own disk.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp
from orbax.checkpoint import tree as ocp_tree

from lovon_jax.config import ConfigError


def _this_process_only() -> dict:
    """Orbax options for a checkpoint that this process reads or writes on its own
    (none with one process: Orbax's defaults)."""
    if jax.process_count() == 1:
        return {}
    index = jax.process_index()
    options = ocp.options.MultiprocessingOptions(
        primary_host=index, active_processes={index}, barrier_sync_key_prefix=f"process{index}"
    )
    return {"multiprocessing_options": options}


def manager(directory: Path, max_to_keep: int = 2) -> ocp.CheckpointManager:
    directory = Path(directory).absolute()
    alone = _this_process_only()
    if alone:  # Orbax creates directories only when every process takes part
        directory.mkdir(parents=True, exist_ok=True)
    options = ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=not alone, **alone)
    return ocp.CheckpointManager(directory, options=options)


def _host_tree(tree: Any) -> Any:
    """With several processes: ``tree`` as Orbax's own nested dicts and lists (the
    same files as ``tree`` itself) of this process's NumPy copies. Orbax refuses to
    write device arrays from one process of several, and NumPy leaves put back into
    some structures turn into device arrays again (Brax's UInt64). Else ``tree``."""
    if jax.process_count() == 1:
        return tree
    return jax.device_get(ocp_tree.serialize_tree(tree, keep_empty_nodes=True))


def save(checkpoints: ocp.CheckpointManager, step: int, tree: Any) -> None:
    checkpoints.save(step, args=ocp.args.StandardSave(_host_tree(tree)))
    checkpoints.wait_until_finished()


def restore(checkpoints: ocp.CheckpointManager, target: Any) -> Any:
    """Restores the latest checkpoint into the structure (and shardings) of target
    (with several processes: as this process's arrays). Checkpoints written by one
    process or by several are the same files."""
    step = checkpoints.latest_step()
    host_target = _host_tree(target)
    restored = checkpoints.restore(step, args=ocp.args.StandardRestore(host_target))
    if host_target is target:
        return restored
    return ocp_tree.deserialize_tree(restored, target, keep_empty_nodes=True)


def save_params(path: Path, params: Any) -> None:
    checkpointer = ocp.StandardCheckpointer(**_this_process_only())
    checkpointer.save(Path(path).absolute(), _host_tree(params), force=True)
    checkpointer.wait_until_finished()


def load_params(path: Path) -> Any:
    """Parameters saved by :func:`save_params`, as NumPy arrays whatever devices saved
    them: left to itself Orbax puts each array back on the device named in the file
    (``cuda:0``), which a CPU machine, or another process, does not have."""
    path = Path(path).absolute()
    if not path.exists():
        raise FileNotFoundError(f"{path}: no parameters saved here")
    checkpointer = ocp.StandardCheckpointer(**_this_process_only())
    metadata = checkpointer.metadata(path)
    metadata = getattr(metadata, "item_metadata", metadata)
    return checkpointer.restore(path, jax.tree.map(lambda m: np.zeros(m.shape, m.dtype), metadata))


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
