"""Several processes (one per host, or per group of GPUs) trained as one JAX program.

A multi-process launch starts the same ``lovon train ...`` command once per process,
each with three environment variables (all or none):

    LOVON_COORDINATOR=HOST:PORT   process 0's address, reachable from every process
                                  (process 0 opens the coordinator on PORT)
    LOVON_NUM_PROCESSES=N         how many processes take part
    LOVON_PROCESS_ID=I            this process: 0 <= I < N, each once
    LOVON_LOCAL_DEVICE_IDS=0,1    optional: the local accelerators this process uses
                                  (several processes on one host)

:func:`initialize_from_env` (called by the CLI's training commands before anything
touches JAX) joins them with ``jax.distributed.initialize``; ``jax.devices()`` then
lists every process's devices, the PPO mesh spans them all, each process steps the
envs of its own devices and XLA's collectives (NCCL on GPUs, gloo on CPUs) reduce the
gradients, so every process holds the same replicated parameters. Without the
variables nothing happens: one process, all its visible devices.

Files: process 0 alone writes the run directory (config, metrics, checkpoints,
exports, summary); a resume reads process 0's checkpoint and broadcasts it, so the
run directory needs no shared filesystem. Inputs that every process reads (the
language run a fine-tuning starts from, a locomotion policy) must be at the same
path on every host.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np

from lovon_jax.config import ConfigError

COORDINATOR = "LOVON_COORDINATOR"
NUM_PROCESSES = "LOVON_NUM_PROCESSES"
PROCESS_ID = "LOVON_PROCESS_ID"
LOCAL_DEVICE_IDS = "LOVON_LOCAL_DEVICE_IDS"
_REQUIRED = (COORDINATOR, NUM_PROCESSES, PROCESS_ID)
T = TypeVar("T")


@dataclasses.dataclass(frozen=True)
class Launch:
    """What ``jax.distributed.initialize`` is given."""

    coordinator: str
    num_processes: int
    process_id: int
    local_device_ids: tuple[int, ...] | None = None


def _integer(name: str, text: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise ConfigError(f"{name}={text!r} is not an integer") from None


def launch_from_env(environ: Mapping[str, str] | None = None) -> Launch | None:
    """The launch the environment asks for, checked; None for a single process.

    Raises:
        ConfigError: some of the variables are set and others not, or they disagree
            (a process id outside 0..N-1, a coordinator without a port, ...).
    """
    environ = os.environ if environ is None else environ
    given = {name: environ[name] for name in _REQUIRED if environ.get(name, "").strip()}
    if not given:
        if environ.get(LOCAL_DEVICE_IDS, "").strip():
            raise ConfigError(f"{LOCAL_DEVICE_IDS} is set but not {', '.join(_REQUIRED)}")
        return None
    missing = [name for name in _REQUIRED if name not in given]
    if missing:
        raise ConfigError(
            f"a multi-process launch needs all of {', '.join(_REQUIRED)}; "
            f"{', '.join(sorted(given))} set but not {', '.join(missing)}"
        )
    coordinator = given[COORDINATOR].strip()
    host, _, port = coordinator.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"{COORDINATOR}={coordinator!r}: expected HOST:PORT (process 0's address)")
    num_processes = _integer(NUM_PROCESSES, given[NUM_PROCESSES])
    process_id = _integer(PROCESS_ID, given[PROCESS_ID])
    if num_processes < 1:
        raise ConfigError(f"{NUM_PROCESSES}={num_processes}: at least 1 process")
    if not 0 <= process_id < num_processes:
        raise ConfigError(
            f"{PROCESS_ID}={process_id} with {NUM_PROCESSES}={num_processes}: "
            f"the process ids are 0..{num_processes - 1}, each given to one process"
        )
    local = None
    if environ.get(LOCAL_DEVICE_IDS, "").strip():
        local = tuple(_integer(LOCAL_DEVICE_IDS, part) for part in environ[LOCAL_DEVICE_IDS].split(","))
    return Launch(coordinator, num_processes, process_id, local)


def initialize_from_env(environ: Mapping[str, str] | None = None) -> bool:
    """Joins the processes of a multi-process launch (see the module's docstring).

    Call it before any JAX computation. Returns True when this process is part of a
    multi-process run (also when it had been joined before), False for one process.
    """
    environ = os.environ if environ is None else environ
    launch = launch_from_env(environ)
    if launch is None:
        return False
    import jax

    if jax.distributed.is_initialized():
        return True
    if not environ.get("JAX_CPU_COLLECTIVES_IMPLEMENTATION"):
        # Cross-process collectives between CPU devices: gloo (jax 0.10's default, set for
        # versions without it; GPUs use NCCL whatever this says).
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(
        coordinator_address=launch.coordinator,
        num_processes=launch.num_processes,
        process_id=launch.process_id,
        local_device_ids=list(launch.local_device_ids) if launch.local_device_ids else None,
    )
    return True


def process_count() -> int:
    import jax

    return jax.process_count()


def is_primary() -> bool:
    """True in the process that writes the run directory (process 0)."""
    import jax

    return jax.process_index() == 0


def to_global(tree: Any, sharding) -> Any:
    """A pytree of host values (the same on every process) as global arrays laid out
    by ``sharding``: each process places only the slices of its own devices.

    Works for one process too (where it is a ``device_put``), and, unlike
    ``jax.device_put``, for a sharding that spans several processes.
    """
    import jax

    def place(x):
        host = np.asarray(jax.device_get(x))
        return jax.make_array_from_callback(host.shape, sharding, lambda index: host[index])

    return jax.tree.map(place, tree)


def from_primary(tree: Any) -> Any:
    """Process 0's values of ``tree`` on every process (host arrays); ``tree``
    unchanged with one process. Every process must call it with the same structure."""
    import jax

    if jax.process_count() == 1:
        return tree
    from jax.experimental import multihost_utils

    return multihost_utils.broadcast_one_to_all(tree)


_WAIT_MS = 7 * 24 * 3600 * 1000  # the others may wait a stage long (process 0 failing ends it sooner)
_messages = itertools.count()


def _from_primary_text(text: str | None) -> str:
    """Process 0's ``text`` on every process, through the coordinator's key-value
    store (no device collective, so the others can wait for hours). Every process
    must call it the same number of times, in the same order."""
    from jax._src import distributed as jax_distributed

    client = jax_distributed.global_state.client
    key = f"lovon/from_primary/{next(_messages)}"
    if is_primary():
        client.key_value_set(key, text)
        return text
    return client.blocking_key_value_get(key, _WAIT_MS)


def share_from_primary(value: Any) -> Any:
    """Process 0's ``value`` (JSON-able) on every process; ``value`` with one process."""
    if process_count() == 1:
        return value
    return json.loads(_from_primary_text(json.dumps(value) if is_primary() else None))


def run_on_primary(work: Callable[[], T]) -> T | None:
    """``work()`` on process 0 alone (writing the run directory); the others wait.

    Returns its result on process 0 and None on the others (with one process: the
    result). When it raises on process 0, every process raises: process 0 the error
    itself, the others a ConfigError (for bad input: a ValueError or a missing file,
    which the CLI turns into exit code 2) or a RuntimeError naming it, so no process
    goes on to wait for the others forever.
    """
    if process_count() == 1:
        return work()
    result, failure, message = None, None, {}
    if is_primary():
        try:
            result = work()
        except Exception as err:  # noqa: BLE001 -- re-raised below, on every process
            failure = err
            message = {"bad_input": isinstance(err, (ValueError, FileNotFoundError)),
                       "error": f"{type(err).__name__}: {err}"}  # fmt: skip
    message = share_from_primary(message)
    if failure is not None:
        raise failure
    if message:
        error = ConfigError if message["bad_input"] else RuntimeError
        raise error(f"process 0 failed: {message['error']}")
    return result

