"""Named configs of the training stages: ``test`` (CI seconds), ``cpu`` (a laptop in
minutes), ``gpu`` (one accelerator), ``paper`` (the paper's sizes and schedule).

Every field can be overridden on the command line with ``--set field.sub=value``.
"""

from __future__ import annotations

import dataclasses

from lovon_jax.envs.locomotion_config import EnvConfig
from lovon_jax.envs.navigation import NavConfig
from lovon_jax.envs.scenes import SceneConfig

from lovon_jax.config import ConfigError, apply_overrides
from lovon_jax.dataset import GeneratorOptions
from lovon_jax.models import SIZES, TransformerConfig

from .ppo import PPOConfig

PRESET_NAMES = ("test", "cpu", "gpu", "paper")


@dataclasses.dataclass(frozen=True)
class LanguageDataConfig:
    """The synthetic dataset of the language stage.

    Attributes:
        num_samples: samples generated for training and validation (paper: 1M).
        seed: the dataset's seed.
        val_fraction: the share held back for validation (paper: 4:1 → 0.2).
        heldout_samples: samples of the held-out-phrasing test set (eval).
        heldout_seed: its seed (distinct from ``seed``, so no sample is shared).
        generator: how samples are drawn: the reference's draws plus boxes near
            each class's thresholds and boxes filling the image (see
            lovon_jax.dataset: without them a small L2MM never learns the
            person's h >= 0.95 and misreads 1.00).
    """

    num_samples: int = 1_000_000
    seed: int = 0
    val_fraction: float = 0.2
    heldout_samples: int = 20_000
    heldout_seed: int = 1_000_003
    generator: GeneratorOptions = GeneratorOptions(boundary_prob=0.25, full_extent_prob=0.05)


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    """AdamW with linear warm-up and cosine decay.

    Attributes:
        learning_rate: peak learning rate (paper: 1e-4).
        weight_decay: AdamW's decoupled weight decay.
        warmup_fraction: share of the steps spent warming up linearly.
        final_lr_fraction: the cosine decays to this share of the peak (1 = constant).
        batch_size: global batch, split over all devices (paper: 512).
        epochs: passes over the training split (paper: 25).
        beta: weight of the motion MSE in β·MSE + CE + CE (paper: 10).
        grad_clip: global gradient-norm clip (0 = off).
    """

    learning_rate: float = 1e-4
    weight_decay: float = 0.01
    warmup_fraction: float = 0.02
    final_lr_fraction: float = 0.05
    batch_size: int = 512
    epochs: int = 25
    beta: float = 10.0
    grad_clip: float = 1.0


@dataclasses.dataclass(frozen=True)
class LanguageConfig:
    """The language stage: pretraining the L2MM and the IOE on synthetic data.

    Attributes:
        data: the dataset.
        l2mm: the L2MM's size (``--size`` picks one of models.SIZES).
        ioe: the IOE's size.
        optim: the optimiser and schedule.
        seed: seed of initialisation, shuffling and dropout.
        compute_dtype: ``auto`` (bfloat16 on GPU/TPU, float32 on CPU), ``float32``
            or ``bfloat16``: the matmul dtype; params stay float32.
        steps_per_call: optimiser steps fused into one jitted ``lax.scan``.
        eval_batch_size: batch of validation and evaluation passes.
        classes: a class-list JSON replacing the 80 COCO classes (None: built in).
        word_dropout: probability of hiding each filler word of the instructions
            behind [UNK] during training, so unseen phrasing does not derail the model.
    """

    data: LanguageDataConfig = LanguageDataConfig()
    l2mm: TransformerConfig = SIZES["base"]
    ioe: TransformerConfig = SIZES["ioe"]
    optim: OptimConfig = OptimConfig()
    seed: int = 0
    compute_dtype: str = "auto"
    steps_per_call: int = 50
    eval_batch_size: int = 4096
    classes: str | None = None
    word_dropout: float = 0.1

    def __post_init__(self):
        check_compute_dtype(self.compute_dtype)
        if self.l2mm.max_len < 64:
            raise ConfigError(f"l2mm.max_len must be at least 64, got {self.l2mm.max_len}")
        if not 0.0 < self.data.val_fraction < 1.0:
            raise ConfigError(f"data.val_fraction must be in (0, 1), got {self.data.val_fraction}")


def check_compute_dtype(name: str) -> None:
    if name not in ("auto", "float32", "bfloat16"):
        raise ConfigError(f"compute_dtype must be auto, float32 or bfloat16, got {name!r}")


_TINY_L2MM = dataclasses.replace(SIZES["tiny"], max_len=64)
CPU_L2MM = TransformerConfig(d_model=64, num_layers=2, num_heads=4, d_ff=256, dropout=0.0)

# The test, cpu and gpu presets label a person target with the follow teacher (the rules with
# lovon_jax.rules.follow_departures) and name a person in one instruction in ten: with legs on
# held-out moving scenes the cpu preset's SR rose from 0.59 / 0.74 to 0.84 / 0.93 (two seeds)
# with the fixed targets' success unchanged (docs/finetune.md, 2026-12-24). The paper preset
# keeps the paper's rules everywhere.
FOLLOW_PERSON = dataclasses.replace(LanguageDataConfig().generator, teacher="follow", followed_prob=0.1)

LANGUAGE_PRESETS: dict[str, LanguageConfig] = {
    "test": LanguageConfig(
        data=LanguageDataConfig(num_samples=4_000, heldout_samples=1_000, generator=FOLLOW_PERSON),
        l2mm=_TINY_L2MM,
        ioe=SIZES["tiny"],
        optim=OptimConfig(learning_rate=3e-3, batch_size=128, epochs=2),
        steps_per_call=5,
        eval_batch_size=1024,
    ),
    "cpu": LanguageConfig(
        data=LanguageDataConfig(num_samples=150_000, heldout_samples=10_000, generator=FOLLOW_PERSON),
        l2mm=CPU_L2MM,
        ioe=TransformerConfig(d_model=32, num_layers=2, num_heads=4, d_ff=128, dropout=0.0, max_len=32),
        optim=OptimConfig(learning_rate=2e-3, batch_size=256, epochs=3),
        steps_per_call=20,
    ),
    "gpu": LanguageConfig(
        data=LanguageDataConfig(generator=FOLLOW_PERSON),
        optim=OptimConfig(learning_rate=5e-4),
        steps_per_call=200,
    ),
    "paper": LanguageConfig(
        optim=OptimConfig(warmup_fraction=0.0, final_lr_fraction=1.0, grad_clip=0.0),
        compute_dtype="float32",
    ),
}


def language_preset(name: str) -> LanguageConfig:
    if name not in LANGUAGE_PRESETS:
        raise ConfigError(f"unknown preset {name!r}: choose one of {', '.join(PRESET_NAMES)}")
    return LANGUAGE_PRESETS[name]


def with_size(config: LanguageConfig, size: str | None) -> LanguageConfig:
    """Replaces the L2MM's size with a named one (small, base, large, reference)."""
    if size is None:
        return config
    if size not in SIZES:
        raise ConfigError(f"unknown size {size!r}: choose one of {', '.join(SIZES)}")
    return dataclasses.replace(config, l2mm=dataclasses.replace(SIZES[size], max_len=64))


# --- locomotion ---------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RefineConfig:
    """The end of a locomotion run, refined in the same command and compiled program: from
    its first iteration on, these settings replace the run's (None: unchanged). What a second,
    refining run from the first one's checkpoint did before (``init_from``), without its second
    compile (about 70 s on an H100) or its fresh optimiser.

    Attributes:
        share: the share of the run's iterations, at its end, that is refined (0: none).
        termination, tracking_lin_vel, tracking_ang_vel: reward scales (``env.rewards``'s).
        turn_in_place_prob, fast_command_prob: the command mix (``env``'s).
        learning_rate, entropy_cost: PPO's (``ppo``'s).
    """

    share: float = 0.0
    termination: float | None = None
    tracking_lin_vel: float | None = None
    tracking_ang_vel: float | None = None
    turn_in_place_prob: float | None = None
    fast_command_prob: float | None = None
    learning_rate: float | None = None
    entropy_cost: float | None = None

    def __post_init__(self):
        if not 0.0 <= self.share < 1.0:
            raise ConfigError(f"refine.share is a share of the run's iterations in [0, 1), got {self.share}")

    @property
    def on(self) -> bool:
        return self.share > 0.0

    def env_config(self, env: EnvConfig) -> EnvConfig:
        """``env`` with the refined settings."""
        rewards = {k: getattr(self, k) for k in ("termination", "tracking_lin_vel", "tracking_ang_vel")}
        mix = {k: getattr(self, k) for k in ("turn_in_place_prob", "fast_command_prob")}
        rewards = dataclasses.replace(env.rewards, **{k: v for k, v in rewards.items() if v is not None})
        return dataclasses.replace(env, rewards=rewards, **{k: v for k, v in mix.items() if v is not None})


@dataclasses.dataclass(frozen=True)
class LocomotionConfig:
    """The locomotion stage: PPO on the MJX velocity-tracking env of one robot.

    Attributes:
        env: the env (rewards, command resampling, randomisation, pushes).
        ppo: PPO's hyper-parameters, the networks' sizes and the schedule.
        init_from: what starts this run, to fine-tune a trained policy (same network
            sizes): a locomotion run (its last checkpoint: policy, value function,
            normaliser) or a policy directory such as ``robots/go2/policy`` (the policy
            and its observation normaliser; the value function starts fresh, so give it
            a ``critic_warmup``); None starts from scratch.
        critic_warmup: share of the run's iterations, at its start, in which PPO's
            policy and entropy terms are off and only the value function trains.
        refine: the run's refining end (off unless ``refine.share`` > 0).
    """

    env: EnvConfig = EnvConfig()
    ppo: PPOConfig = PPOConfig()
    init_from: str | None = None
    critic_warmup: float = 0.0
    refine: RefineConfig = RefineConfig()

    def __post_init__(self):
        if not 0.0 <= self.critic_warmup < 1.0:
            raise ConfigError(f"critic_warmup is a share of the run's iterations in [0, 1), "
                              f"got {self.critic_warmup}")  # fmt: skip


_TINY_PPO = PPOConfig(num_envs=8, unroll_length=4, num_minibatches=2, num_updates_per_batch=1,
                      num_timesteps=64, iterations_per_call=1, policy_hidden=(16, 16),
                      value_hidden=(16, 16))  # fmt: skip
_CPU_PPO = PPOConfig(num_envs=256, num_minibatches=8, num_timesteps=2_000_000,
                     iterations_per_call=5, policy_hidden=(128, 128), value_hidden=(128, 128))  # fmt: skip
_GPU_PPO = PPOConfig(num_timesteps=150_000_000, iterations_per_call=20)

LOCOMOTION_PRESETS: dict[str, LocomotionConfig] = {
    "test": LocomotionConfig(env=EnvConfig(episode_length_s=1.0), ppo=_TINY_PPO),
    "cpu": LocomotionConfig(ppo=_CPU_PPO),
    "gpu": LocomotionConfig(ppo=_GPU_PPO),
    "paper": LocomotionConfig(ppo=dataclasses.replace(_GPU_PPO, num_timesteps=400_000_000)),
}
# Per robot, on top of a preset. A biped needs longer to learn to balance than a quadruped.
# The Go2's is the one-command recipe of 2026-12-23 (docs/runs/2026-12-23-gpu-refine-one-run/,
# run v1), its last 16 % refined (the dear fall and the command mix that earlier refining runs
# had needed a second command for), with the policy seeing its velocity since 2026-12-24
# (docs/runs/2026-12-24-gpu-linvel/): 422.7M steps in 9.1 minutes of training, 0.48 % falls
# and a linear error of 0.065-0.077 m/s; it is the shipped robots/go2/policy.
_ROBOT_OVERRIDES = {
    ("gpu", "h1_2"): ("ppo.num_timesteps=250000000",),
    ("gpu", "go2"): (
        "env.policy_lin_vel=true",
        "env.push_max_speed=0.75", "env.rewards.termination=-10", "env.rewards.tracking_lin_vel=1.5",
        "ppo.entropy_cost=0.005", "ppo.num_minibatches=8", "ppo.num_updates_per_batch=2",
        "ppo.num_timesteps=445000000", "refine.share=0.16", "refine.termination=-100",
        "refine.tracking_ang_vel=1.5", "refine.turn_in_place_prob=0.3", "refine.fast_command_prob=0.3",
        "refine.learning_rate=1e-4", "refine.entropy_cost=0.003",
    ),
    # The B2's one-command recipe (docs/runs/2026-12-24-gpu-linvel/): the 2026-12-14 scratch
    # recipe, the refining's command mix from the start and its last 20 % refined, seeing its
    # velocity: 285.1M steps in 8.9 minutes, 1.74 % falls (the shipped B2, four commands: 0.75 %).
    ("gpu", "b2"): (
        "env.policy_lin_vel=true",
        "env.push_max_speed=0.75", "env.rewards.termination=-2", "env.rewards.tracking_lin_vel=1.5",
        "env.fast_command_prob=0.3", "env.turn_in_place_prob=0.3",
        "ppo.entropy_cost=0.005", "ppo.num_minibatches=8", "ppo.num_updates_per_batch=2",
        "ppo.num_timesteps=320000000", "refine.share=0.2", "refine.termination=-100",
        "refine.tracking_ang_vel=1.5", "refine.learning_rate=1e-4", "refine.entropy_cost=0.003",
    ),
}  # fmt: skip
# The air time a step must exceed to earn the air-time reward, by the robot's natural swing
# time (about sqrt(leg length)): at legged_gym's 0.5 s every touchdown of a Go2's 0.2-0.25 s
# trot swing costs, about 2 per second against the 0.2 per second that turning on the spot at
# 0.3 rad/s gains, so the Go2 learnt to stand instead of turning on the spot.
_ROBOT_AIR_TIME_S = {"go2": 0.2, "b2": 0.25, "h1_2": 0.5}


def locomotion_preset(name: str, robot: str) -> LocomotionConfig:
    if name not in LOCOMOTION_PRESETS:
        raise ConfigError(f"unknown preset {name!r}: choose one of {', '.join(PRESET_NAMES)}")
    config = apply_overrides(LOCOMOTION_PRESETS[name], _ROBOT_OVERRIDES.get((name, robot), ()))
    if robot in _ROBOT_AIR_TIME_S:
        rewards = dataclasses.replace(
            config.env.rewards, feet_air_time_threshold=_ROBOT_AIR_TIME_S[robot]
        )
        config = dataclasses.replace(config, env=dataclasses.replace(config.env, rewards=rewards))
    return config


# --- navigation (the L2MM fine-tuned in closed loop) ----------------------------


@dataclasses.dataclass(frozen=True)
class NavigationConfig:
    """The navigation stage: PPO + imitation + grounding on the pretrained L2MM.

    Attributes:
        nav: the navigation env (kinematic base or full physics, rewards, executor).
        scenes: the scene generator's sizes and ranges.
        scenarios: the scenarios the training scenes are drawn from (equal shares).
        scenes_per_scenario: training scenes per scenario (train split).
        scene_seed: their seed.
        ppo: PPO's hyper-parameters (the policy is the L2MM; value_hidden sizes
            the critic MLP on privileged features; policy_hidden is unused). The rate
            warms up over the first 30 % of SGD steps: without it Adam's first steps
            raised the imitation MSE 4x above the pretrained model's (docs/finetune.md).
        beta: weight of the motion MSE in the supervised terms (as pretraining).
        reinforcement_weight: weight of the PPO term (0 = imitation only, the
            ablation's arm; the value function is still fitted).
        critic_warmup: share of the run's iterations, at its start, in which the PPO
            policy term is off (the critic, imitation and grounding still train), so
            the policy is not pushed along the advantages of a critic that has not
            yet learnt the returns.
        imitation_start, imitation_end: weight of the imitation term, annealed
            linearly over the run.
        grounding_weight: weight of the supervised term on synthetic samples.
        speed_hold_weight: weight of an L1 term on the L2MM's mean forward speed
            against the instruction's on the visited running steps
            (``finetune.speed_hold``: the env's speed reward alone did not hold it).
        grounding_batch: synthetic samples per minibatch.
        grounding_samples: synthetic training samples drawn for it.
        heldout_samples: synthetic held-out samples measured after every call.
        init_log_std: initial log standard deviation of the motion (m/s, rad/s).
        validation_scenes_per_scenario: validation scenes per scenario (train split,
            seeds the training pool does not use; never held-out ones). Before training
            and after every call the L2MM runs them deterministically, and ``best/``
            keeps the parameters with the highest validation success, ties broken by
            SPL (the pretrained ones until a call beats them); 0 keeps the last call's
            parameters.
        best_spl_margin: at the same validation success, a call replaces the best only
            with an SPL more than this higher. Without it the cpu ablation's lr-3e-5
            imitation arm handed on a call at SPL 0.86474 against the pretrained 0.86471.
        validation_every: validate after every this many calls (and after the last):
            on an H200 a validation (160 scenes to their time limit) takes 8 s, half
            of a gpu-preset call.
        max_grounding_drop_points: a call whose synthetic held-out mission accuracy
            is more than this many points below the pretrained model's is not
            eligible as the best.
        compute_dtype: the L2MM's matmul dtype in the rollouts and the updates, as the
            language stage's (``auto``: bfloat16 on GPU/TPU); params stay float32, and
            validation and the held-out accuracy compute in float32, as the runtime does.
    """

    nav: NavConfig = NavConfig(kinematic=False)
    scenes: SceneConfig = SceneConfig()
    scenarios: tuple[str, ...] = ("static", "multigoal", "moving", "displaced", "pushed")
    scenes_per_scenario: int = 256
    scene_seed: int = 0
    ppo: PPOConfig = PPOConfig(num_envs=2048, unroll_length=32, num_minibatches=16,
                               learning_rate=1e-4, learning_rate_warmup=0.3, entropy_cost=1e-3, discounting=0.99,
                               normalize_observations=False, num_timesteps=6_553_600,
                               iterations_per_call=5, value_hidden=(256, 256))  # fmt: skip
    beta: float = 10.0
    reinforcement_weight: float = 1.0
    critic_warmup: float = 0.0
    imitation_start: float = 1.0
    imitation_end: float = 0.1
    grounding_weight: float = 1.0
    speed_hold_weight: float = 5.0
    grounding_batch: int = 256
    grounding_samples: int = 100_000
    heldout_samples: int = 5_000
    init_log_std: float = -2.3
    validation_scenes_per_scenario: int = 32
    validation_every: int = 1
    best_spl_margin: float = 0.005
    max_grounding_drop_points: float = 0.5
    compute_dtype: str = "auto"

    def __post_init__(self):
        check_compute_dtype(self.compute_dtype)
        if self.validation_every < 1:
            raise ConfigError(f"validation_every must be at least 1, got {self.validation_every}")
        if self.best_spl_margin < 0:
            raise ConfigError(f"best_spl_margin must be 0 or more (a negative one lets a lower SPL "
                              f"replace the best), got {self.best_spl_margin}")


NAVIGATION_PRESETS: dict[str, NavigationConfig] = {
    "test": NavigationConfig(
        nav=NavConfig(kinematic=False, episode_length_s=3.0),
        scenarios=("static", "moving"), scenes_per_scenario=2,
        ppo=PPOConfig(num_envs=4, unroll_length=4, num_minibatches=2, num_updates_per_batch=1,
                      normalize_observations=False, num_timesteps=32, iterations_per_call=1,
                      value_hidden=(16,)),
        grounding_batch=32, grounding_samples=1_000, heldout_samples=500,
        validation_scenes_per_scenario=2,
    ),
    "cpu": NavigationConfig(
        nav=NavConfig(kinematic=True), scenes_per_scenario=32,
        ppo=PPOConfig(num_envs=64, unroll_length=32, num_minibatches=4, num_updates_per_batch=2,
                      learning_rate=3e-4, learning_rate_warmup=0.3, entropy_cost=1e-3, discounting=0.99,
                      normalize_observations=False, num_timesteps=100_000, iterations_per_call=5,
                      value_hidden=(64, 64)),  # the L2MM's SGD dominates on a CPU: ~7 s per iteration
        grounding_batch=64, grounding_samples=20_000, heldout_samples=2_000,
        validation_scenes_per_scenario=12,
    ),
    # 20 calls: in two 20-call runs validation success was flat from the second call on
    # (0.88-0.94, best at calls 8 and 16; docs/finetune.md, 2026-12-14), and the rate warm-up
    # and the imitation anneal scale with the run, so each was a whole schedule.
    "gpu": NavigationConfig(validation_every=2),
    "paper": NavigationConfig(ppo=dataclasses.replace(NavigationConfig().ppo, num_timesteps=60_000_000),
                              validation_every=2),
}  # fmt: skip


def navigation_preset(name: str) -> NavigationConfig:
    if name not in NAVIGATION_PRESETS:
        raise ConfigError(f"unknown preset {name!r}: choose one of {', '.join(PRESET_NAMES)}")
    return NAVIGATION_PRESETS[name]
