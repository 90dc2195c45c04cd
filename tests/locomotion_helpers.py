"""Test helpers for the locomotion runtime and eval: a randomly initialised policy
(the runtime's ``save_random_policy``) and the robot facts a trainer writes."""

from __future__ import annotations

from lovon_jax.runtime.locomotion_policy import robot_meta as policy_meta
from lovon_jax.runtime.locomotion_policy import save_random_policy

__all__ = ["policy_meta", "save_random_policy"]
