"""CoachGAN beyond the plane: a FetchReach expert teaches 3D arms of 4, 6 and 7 joints.

For every seed: train the expert with SB3 (SAC with hindsight experience replay on
gymnasium-robotics' ``FetchReach-v4``, its sparse reward), record its ISV dataset (the goal and
the gripper position at the end of each of its episodes on FetchReach's own goals that end
within 0.05 m), fit the teacher (three conditional WGAN-GP starts judging together on (goal,
gripper) pairs: :func:`~coachgan_sb3.coachgan.teacher.fit_teachers`) and, through
:class:`~coachgan_sb3.CoachGANStudent` with each arm's analytic tool kinematics
(:class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK3D`) and
:func:`~coachgan_sb3.coachgan.transfer.teach_student` (four starts screened for 500 steps by
the teacher's verdict, the best one trained on), students for the shipped arms of
``ArmReach3D-v0`` (``arm4``, ``arm6`` and Gymnasium's 7-joint ``pusher``), which never step
their env. The expert's frame is the students' frame: ``ArmReach3D-v0`` draws FetchReach-v4's
goals in FetchReach's world frame.

The expert's settings are the planar expert's
(:data:`~coachgan_sb3.coachgan.reacher.expert.SAC_HER_KWARGS`): rl-zoo3's SAC recipe for
FetchReach (HER ``future`` with 4 sampled goals, batch 256, learning rate 1e-3, gamma 0.95,
1000 learning starts, [64, 64] networks) with tau 0.05 where the zoo's ``sac.yml`` keeps SB3's
0.005 (both reached 1.0 success in 3000 steps on seed 0), behind ``VecNormalize`` of every
observation key as the zoo's ``normalize: True`` (the reward, in [-1, 0], left as it is).

Baseline, per arm: SAC + HER from scratch on that arm's ``ArmReach3D-v0`` (sparse reward, the
expert's recipe and normalisation), for the wall time the transfer took for that arm (ISV
dataset + teacher + that student), the making of its env and model included
(:class:`~benchmarks.callbacks.TimeBudget` for the rest); two at a time, one on each core,
the first starting on the second core as soon as its student is done. The env is not a
GoalEnv, so :class:`GoalArmReach3D` presents it as one to HER: ``observation`` the joints' cos,
sin and speeds, ``achieved_goal`` the tool, ``desired_goal`` the goal, FetchReach's sparse
reward as ``compute_reward``.

Success, on the same 500 held-out goals for every model (the goals of the expert's evaluation
episodes, drawn by FetchReach-v4 itself from fixed seeds apart from training's: its initial
gripper position plus uniform(-0.15, 0.15) m per axis), with FetchReach's radius of 0.05 m:

- expert: FetchReach-v4's ``is_success`` at the end of the 50-step episode, acting every step
  (deterministic).
- student: one pose sampled per goal, commanded at every step of the 50-step episode of
  ``ArmReach3D-v0`` (the servos drive the arm there from the starting pose and hold it);
  success: ``is_success`` (tool within the radius) after the last step;
  ``analytic_success``: the forward kinematics of the commanded pose lies within the radius.
  Also for each arm's untrained student.
- baseline: its deterministic policy acting every step of the same episodes, ``is_success``
  after the last step.

Writes ``OUT/results.json`` (per seed and aggregated over the seeds), ``OUT/coachgan_fetch.png``
(the first seed's reached points against their goals per arm, seen from above and from the
side, and every model's success) and per seed the expert's ISV dataset and the teacher
(``OUT/seed<k>/isv_dataset.npz``, read by :func:`load_isv_dataset`; ``teacher.pt``, read by
:func:`~coachgan_sb3.coachgan.teacher.load_teacher`). Several seeds run side by side as the
runs of a sweep (:mod:`benchmarks.sweep`: Ray tasks, or ``--serial``), each kept in
``OUT/runs/`` as it finishes. Usage::

    python -m benchmarks.coachgan_fetch --out runs/fetch --preset smoke --serial  # ~1 min
    python -m benchmarks.coachgan_fetch --out runs/fetch              # ~14 min a seed
    python -m benchmarks.coachgan_fetch --out runs/fetch --seeds 3
    # the same experts and ISV datasets, other teacher or student settings
    python -m benchmarks.coachgan_fetch --out runs/fetch2 --expert-from runs/fetch \
        --teacher-steps 3000

``--expert-from RUN`` takes each seed's expert scores, ISV dataset and their seconds from RUN
(an earlier run's ``--out``, of the same ``expert_steps``, ``isv_episodes`` and ``held_out``),
and draws the held-out goals again from their seeds, without the expert (FetchReach draws a goal
at each reset; its steps do not touch its random generator). The SAC + HER baselines train for
the new transfer's seconds again, so only they differ from what RUN would give.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import gymnasium_robotics
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import coachgan_envs  # noqa: F401  (registers ArmReach3D-v0)
from benchmarks.callbacks import TimeBudget
from benchmarks.coachgan_reacher import (
    Preset,
    load_saved_expert,
    preset_and_expert_from,
    summarize,
)
from benchmarks.figures import mean_bars, pyplot, save_figure
from benchmarks.harness import (
    TEACHER_STUDENT_OVERRIDES,
    StageClock,
    add_expert_from,
    add_out,
    add_preset,
    add_preset_overrides,
    add_seed_count,
    print_stage_times,
    print_table,
    stats,
    study_parser,
    study_payload,
    timed,
    write_json,
)
from benchmarks.sweep import (
    InlineExecutor,
    Run,
    SweepOptions,
    add_sweep_options,
    run_grid,
    second_core,
)
from coachgan_envs.arm3d import SHIPPED_ARMS
from coachgan_envs.atomic import atomic_write
from coachgan_envs.reacher.reach3d import (
    FETCH_DISTANCE_THRESHOLD,
    FETCH_INITIAL_GRIPPER_XPOS,
    FETCH_TARGET_RANGE,
)
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.reacher.expert import SAC_HER_KWARGS
from coachgan_sb3.coachgan.teacher import fit_teachers
from coachgan_sb3.coachgan.transfer import teach_student

gym.register_envs(gymnasium_robotics)

EXPERT_ENV_ID = "FetchReach-v4"
STUDENT_ENV_ID = "ArmReach3D-v0"
#: The student arms: ``ArmReach3D-v0``'s shipped arms (4, 6 and 7 joints).
STUDENT_ARMS: tuple[str, ...] = tuple(SHIPPED_ARMS)
#: ``VecNormalize`` of the expert and the baselines: every observation key normalised (rl-zoo3's
#: ``normalize: True``; FetchReach's positions sit ~1 m from the origin and span 0.3 m), the
#: sparse reward left as it is (it lies in [-1, 0]).
VEC_NORMALIZE_KWARGS: dict[str, Any] = {"norm_obs": True, "norm_reward": False}
#: Seed of the first reset of held-out copy ``k`` is ``HELD_OUT_SEED + k``.
HELD_OUT_SEED = 12_345
#: Seed of the first reset of ISV copy ``k`` of seed ``s``: ``ISV_SEED + PLAY_ENVS * s + k``.
ISV_SEED = 1_000_000
#: Env copies played side by side (their observations batched for the policy).
PLAY_ENVS = 25
#: Held-out goals drawn in the figure, per arm.
FIGURE_GOALS = 120


PRESETS = {
    # The whole pipeline in about a minute: an expert of 2500 steps (~0.5 success on seed 0),
    # enough to give the teacher some pairs; the rest barely trained.
    "smoke": Preset(
        expert_steps=2500,
        isv_episodes=50,
        teacher_steps=20,
        student_steps=20,
        restarts=2,
        screen_steps=10,
        teacher_members=2,
        held_out=20,
    ),
    # The expert reached 1.0 success on 40 goals after 3000 steps (seed 0, tau 0.05 or 0.005;
    # 0.3-0.5 after 2500): 10k steps leave it a margin (rl-zoo3 trains 20k). From that 3000-step
    # expert, 200 ISV episodes, one teacher start of 300 steps and 600 student steps already
    # gave arm4 and pusher students 1.0 success on 100 held-out goals (seed 0). The ISV
    # episodes, teacher and screening as the planar study's; the students' steps cut from its
    # 8000 so that each trains in <= 60 s (4.3-6.5 ms a step on a shared core: 4 x 500
    # screening + 5500 steps).
    "default": Preset(
        expert_steps=10_000,
        isv_episodes=2000,
        teacher_steps=1500,
        student_steps=6000,
        restarts=4,
        screen_steps=500,
    ),
}


# --- the envs ---------------------------------------------------------------------------------


class GoalArmReach3D(gym.ObservationWrapper):
    """``ArmReach3D-v0`` as a GoalEnv, for HER: a ``Dict`` observation of ``observation`` (the
    joints' cos, sin and speeds), ``achieved_goal`` (the tool position) and ``desired_goal``
    (the goal), and ``compute_reward``, FetchReach's sparse reward (-1 beyond the env's
    ``distance_threshold``, else 0), which is what the wrapped env gives with
    ``reward_type="sparse"``. Reset options and infos pass through."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        reach = env.unwrapped
        if reach.reward_type != "sparse":
            raise ValueError("GoalArmReach3D needs ArmReach3D-v0 with reward_type='sparse'")
        self.n_joints = n = reach.n_joints
        self.distance_threshold = reach.distance_threshold

        def box(size: int) -> spaces.Box:
            return spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)

        self.observation_space = spaces.Dict(
            {"observation": box(3 * n), "achieved_goal": box(3), "desired_goal": box(3)}
        )

    def observation(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        n = self.n_joints
        return {
            "observation": np.concatenate([obs[: 2 * n], obs[2 * n + 3 : 3 * n + 3]]),
            "achieved_goal": obs[3 * n + 3 :].copy(),
            "desired_goal": obs[2 * n : 2 * n + 3].copy(),
        }

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        distance = np.linalg.norm(np.asarray(achieved_goal) - desired_goal, axis=-1)
        return -(distance > self.distance_threshold).astype(np.float32)


def goal_arm_env(arm: str) -> GoalArmReach3D:
    """The baseline's env: ``ArmReach3D-v0`` of ``arm`` with the sparse reward, as a GoalEnv."""
    return GoalArmReach3D(gym.make(STUDENT_ENV_ID, arm=arm, reward_type="sparse"))


def train_sac_her(
    env_id: str, total_timesteps: int, seed: int, seconds: float | None = None, **env_kwargs: Any
) -> SAC:
    """SAC + HER (:data:`SAC_HER_KWARGS`) behind ``VecNormalize`` on one env: ``env_id`` made
    with ``env_kwargs``, or, for ``STUDENT_ENV_ID``, that arm's :func:`goal_arm_env`; for
    ``total_timesteps`` steps or, given ``seconds``, until that many seconds from this call
    have passed, the making of the env and the model included
    (:class:`~benchmarks.callbacks.TimeBudget` for what is left of them). Act on plain envs
    through :class:`~coachgan_sb3.coachgan.experts.NormalizedPolicy`."""
    start = time.perf_counter()
    if env_id == STUDENT_ENV_ID:
        venv = make_vec_env(goal_arm_env, env_kwargs=env_kwargs, seed=seed)
    else:
        venv = make_vec_env(env_id, env_kwargs=env_kwargs, seed=seed)
    venv = VecNormalize(venv, **VEC_NORMALIZE_KWARGS)
    model = SAC("MultiInputPolicy", venv, seed=seed, device="cpu", **SAC_HER_KWARGS)
    budget = None if seconds is None else TimeBudget(seconds - (time.perf_counter() - start))
    return model.learn(total_timesteps, callback=budget)


# --- playing episodes -------------------------------------------------------------------------


@dataclass(frozen=True)
class Episodes:
    """One row per played episode: its goal, where the gripper (tool) ended and whether it
    ended within the radius (``is_success`` of the last step)."""

    goal: np.ndarray  #: ``(n, 3)``
    reached: np.ndarray  #: ``(n, 3)``
    success: np.ndarray  #: ``(n,)`` bool

    @property
    def distance(self) -> np.ndarray:
        return np.linalg.norm(self.reached - self.goal, axis=1)

    def scores(self) -> dict[str, float]:
        return {
            "success": float(self.success.mean()),
            "median_error_m": float(np.median(self.distance)),
        }


def _batch(observations: list[Any]) -> Any:
    if isinstance(observations[0], dict):
        return {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    return np.stack(observations)


def fetch_outcome(obs: dict[str, np.ndarray], info: dict[str, Any]) -> tuple:
    """FetchReach's goal, gripper position and success after an episode's last step."""
    return obs["desired_goal"], obs["achieved_goal"], bool(info["is_success"])


def arm_outcome(obs: Any, info: dict[str, Any]) -> tuple:
    """ArmReach3D's goal, tool position and success after an episode's last step."""
    return info["condition"], info["tool_position"], bool(info["is_success"])


def play(
    envs: Sequence[gym.Env],
    n_episodes: int,
    act: Callable[[np.ndarray, Any], np.ndarray],
    outcome: Callable[[Any, dict[str, Any]], tuple],
    seed: int,
    goals: np.ndarray | None = None,
) -> Episodes:
    """Play ``n_episodes`` episodes on the copies ``envs`` side by side, episode ``i`` in round
    ``i // len(envs)`` on copy ``i % len(envs)``, whose first reset is seeded ``seed + k``.

    Args:
        envs: copies of one env, each with its time limit.
        n_episodes: episodes to play.
        act: ``act(indices, observations)``, the actions of a round's episodes from their
            batched observations (a dict of arrays for a Dict observation).
        outcome: ``(goal, reached, success)`` from an episode's last observation and info.
        seed: seed of the copies' first resets.
        goals: the goal of every episode, passed as reset option ``condition``; ``None``: the
            env draws its own (FetchReach, which takes no options).
    """
    rows = []
    for start in range(0, n_episodes, len(envs)):
        indices = np.arange(start, min(start + len(envs), n_episodes))
        playing = envs[: len(indices)]
        observations = [
            env.reset(
                seed=seed + k if start == 0 else None,
                options=None if goals is None else {"condition": goals[i]},
            )[0]
            for k, (env, i) in enumerate(zip(playing, indices, strict=True))
        ]
        infos: list[dict[str, Any]] = [{} for _ in playing]
        done = np.zeros(len(playing), dtype=bool)
        while not done.all():
            actions = act(indices, _batch(observations))
            for k, env in enumerate(playing):
                if not done[k]:
                    observations[k], _, terminated, truncated, infos[k] = env.step(actions[k])
                    done[k] = terminated or truncated
        rows.extend(outcome(o, info) for o, info in zip(observations, infos, strict=True))
    goal, reached, success = zip(*rows, strict=True)
    return Episodes(np.array(goal), np.array(reached), np.array(success, dtype=bool))


def drawn_goals(envs: Sequence[gym.Env], n_episodes: int, seed: int) -> np.ndarray:
    """The goals FetchReach draws for :func:`play` on ``envs`` with the same ``n_episodes`` and
    ``seed``, without playing: each is drawn at a reset, in :func:`play`'s order, and the
    episodes' steps do not touch the env's random generator."""
    goals = []
    for start in range(0, n_episodes, len(envs)):
        for k, env in enumerate(envs[: min(len(envs), n_episodes - start)]):
            obs, _ = env.reset(seed=seed + k if start == 0 else None)
            goals.append(obs["desired_goal"])
    return np.array(goals)


def policy_actions(model: Any) -> Callable[[np.ndarray, Any], np.ndarray]:
    """The deterministic actions of an SB3 model trained behind ``VecNormalize``."""
    policy = NormalizedPolicy(model)
    return lambda _, observations: policy.predict(observations, deterministic=True)[0]


# --- the ISV dataset --------------------------------------------------------------------------


def save_isv_dataset(path: Path, goals: np.ndarray, grippers: np.ndarray, episodes: int) -> Path:
    """The teacher's pairs (``goals``, ``gripper_positions``: the episodes that ended within the
    radius) and the number of episodes played, as one ``.npz`` written atomically."""
    with atomic_write(path) as f:
        np.savez(
            f,
            goals=goals,
            gripper_positions=grippers,
            episodes=np.array(episodes),
            distance_threshold=np.array(FETCH_DISTANCE_THRESHOLD),
        )
    return path


def load_isv_dataset(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The ``(goals, gripper_positions)`` pairs of a dataset written by :func:`save_isv_dataset`."""
    with np.load(path) as data:
        return data["goals"], data["gripper_positions"]


# --- one seed ---------------------------------------------------------------------------------


def log(msg: str) -> None:
    print(msg, flush=True)


def expert_and_dataset(
    seed: int,
    preset: Preset,
    clock: StageClock,
    results: dict[str, Any],
    seconds: dict[str, float],
    extra: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Train ``seed``'s expert, score it on the held-out goals and record its ISV dataset
    (filling in ``results``, ``seconds`` and ``extra``): the teacher's ``(goals, grippers)``
    pairs and the held-out goals."""

    log(f"[seed {seed}] expert: SAC + HER on {EXPERT_ENV_ID}, {preset.expert_steps} steps")
    with clock("expert: training"):
        model, seconds["expert"] = timed(train_sac_her, EXPERT_ENV_ID, preset.expert_steps, seed)
    with clock("expert: held-out episodes"):
        fetch = [gym.make(EXPERT_ENV_ID) for _ in range(min(PLAY_ENVS, preset.held_out))]
        held_out = play(fetch, preset.held_out, policy_actions(model), fetch_outcome, HELD_OUT_SEED)
    held = held_out.goal  # drawn by FetchReach: every model is scored on these
    results["expert"] = held_out.scores()

    log(f"[seed {seed}] ISV dataset: {preset.isv_episodes} expert episodes on FetchReach goals")
    isv_seed = ISV_SEED + PLAY_ENVS * seed
    with clock("ISV dataset"):
        fetch += [gym.make(EXPERT_ENV_ID) for _ in range(len(fetch), PLAY_ENVS)]
        fetch = fetch[: min(PLAY_ENVS, preset.isv_episodes)]
        dataset, seconds["isv_dataset"] = timed(
            play, fetch, preset.isv_episodes, policy_actions(model), fetch_outcome, isv_seed
        )
    for env in fetch:
        env.close()
    goals, grippers = dataset.goal[dataset.success], dataset.reached[dataset.success]
    extra["isv"] = {
        "episodes": preset.isv_episodes,
        "teacher_pairs": len(goals),
        "success_rate": float(dataset.success.mean()),
        "median_error_m_of_pairs": float(np.median(dataset.distance[dataset.success]))
        if len(goals)
        else float("nan"),
    }
    return goals, grippers, held


def run_seed(seed: int, preset: dict, out: str, expert_from: str | None = None) -> dict:
    """One seed of the study (a run of the sweep, ``preset`` a :class:`Preset` as a dict): its
    results, seconds and extras, and under ``"figure"`` what :func:`make_figure` draws of it.
    With ``expert_from`` (the folder of an earlier run) the expert's scores, ISV dataset and
    their seconds are that run's, and the held-out goals are drawn again (:func:`drawn_goals`)."""
    preset = Preset(**preset)
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    clock = StageClock()
    results, seconds, extra = {}, {}, {}

    artifacts = Path(out) / f"seed{seed}"
    if expert_from is None:
        goals, grippers, held = expert_and_dataset(seed, preset, clock, results, seconds, extra)
        save_isv_dataset(artifacts / "isv_dataset.npz", goals, grippers, preset.isv_episodes)
    else:
        log(f"[seed {seed}] expert and ISV dataset: loaded from {expert_from}")
        dataset_path, record = load_saved_expert(Path(expert_from), seed, results, seconds)
        extra["isv"], extra["expert_from"] = record["extra"]["isv"], expert_from
        goals, grippers = load_isv_dataset(dataset_path)
        with atomic_write(artifacts / "isv_dataset.npz") as f:
            f.write(dataset_path.read_bytes())
        with clock("expert: held-out goals drawn again"):
            fetch = [gym.make(EXPERT_ENV_ID) for _ in range(min(PLAY_ENVS, preset.held_out))]
            held = drawn_goals(fetch, preset.held_out, HELD_OUT_SEED)
        for env in fetch:
            env.close()
    log(f"  expert: {results['expert']}")
    if len(goals) < 2:
        raise SystemExit(f"the expert gave {len(goals)} (goal, gripper) pairs: train it longer")

    log(
        f"[seed {seed}] teacher: {preset.teacher_members} x {preset.teacher_steps} steps on "
        f"{len(goals)} pairs"
    )
    with clock("teacher"):
        teacher, seconds["teacher"] = timed(
            fit_teachers, goals, grippers, preset.teacher_steps, preset.teacher_members, seed
        )
    extra["teacher_calibration"] = teacher.calibration
    teacher.save(artifacts / "teacher.pt")

    figure = {"held": held[:FIGURE_GOALS].tolist(), "students": {}}
    extra["transfer_seconds"], extra["baseline_steps"] = {}, {}
    # SAC + HER from scratch per arm, for that arm's transfer time, shares the two cores: the
    # second core takes the first, third, ... arm's baseline as soon as its student is done,
    # this process the others once the students are.
    here = InlineExecutor()
    with second_core() as worker:
        jobs: dict[str, Future] = {}  # arm -> its baseline's scores, steps and seconds
        for k, arm_name in enumerate(STUDENT_ARMS):
            env = gym.make(STUDENT_ENV_ID, arm=arm_name)
            arm = env.unwrapped.arm
            copies = [env] + [gym.make(STUDENT_ENV_ID, arm=arm_name) for _ in range(1, PLAY_ENVS)]
            copies = copies[: min(PLAY_ENVS, len(held))]
            name = f"student_{arm_name}"
            with clock("students: untrained"):
                untrained = teach_student(env, teacher, "analytic", n_steps=0, seed=seed)
            with clock("students: scoring"):
                results[f"untrained_{name}"], _ = score_student(untrained, arm, copies, held, seed)
            seconds[f"untrained_{name}"] = 0.0
            log(
                f"[seed {seed}] {name} ({arm.n_joints} joints): {preset.restarts} starts x "
                f"{preset.screen_steps} steps, the best to {preset.student_steps}"
            )
            with clock("students: training"):
                student, seconds[name] = timed(
                    teach_student,
                    env,
                    teacher,
                    "analytic",
                    n_steps=preset.student_steps,
                    seed=seed,
                    restarts=preset.restarts,
                    screen_steps=preset.screen_steps,
                )
            with clock("students: scoring"):
                results[name], played = score_student(student, arm, copies, held, seed)
            figure["students"][arm_name] = {
                "n_joints": arm.n_joints,
                "reached": played.reached[:FIGURE_GOALS].tolist(),
                "success": played.success[:FIGURE_GOALS].tolist(),
            }
            log(f"  {name}: {results[name]} in {seconds[name]:.1f} s")

            transfer = seconds["isv_dataset"] + seconds["teacher"] + seconds[name]
            extra["transfer_seconds"][arm_name] = transfer
            if k % 2 == 0:
                # In a one-CPU task the "worker" runs it here and now: its time is the stage's
                with clock("baselines"):
                    jobs[arm_name] = worker.submit(sac_her_baseline, arm_name, seed, transfer, held)
        with clock("baselines"):
            for arm_name in STUDENT_ARMS:
                if arm_name not in jobs:
                    transfer = extra["transfer_seconds"][arm_name]
                    jobs[arm_name] = here.submit(sac_her_baseline, arm_name, seed, transfer, held)
            for arm_name in STUDENT_ARMS:
                baseline = f"sac_her_scratch_{arm_name}"
                scores, steps, seconds[baseline] = jobs[arm_name].result()
                results[baseline], extra["baseline_steps"][arm_name] = scores, steps
                log(
                    f"  {baseline}: {scores} after {steps} steps in "
                    f"{extra['transfer_seconds'][arm_name]:.1f} s (the transfer's)"
                )
    extra["stage_seconds"] = clock.seconds
    return {"results": results, "seconds": seconds, "extra": extra, "figure": figure}


def sac_her_baseline(
    arm_name: str, seed: int, seconds: float, goals: np.ndarray
) -> tuple[dict[str, float], int, float]:
    """SAC + HER from scratch on arm ``arm_name``'s env for ``seconds`` of wall time (one torch
    thread), scored on ``goals`` acting every step: its scores, env steps and seconds."""
    torch.set_num_threads(1)
    model, took = timed(train_sac_her, STUDENT_ENV_ID, 10**9, seed, seconds=seconds, arm=arm_name)
    copies = [goal_arm_env(arm_name) for _ in range(min(PLAY_ENVS, len(goals)))]
    played = play(copies, len(goals), policy_actions(model), arm_outcome, HELD_OUT_SEED, goals)
    return played.scores(), int(model.num_timesteps), took


def score_student(
    student: Any, arm: Any, copies: Sequence[gym.Env], goals: np.ndarray, seed: int
) -> tuple[dict[str, float], Episodes]:
    """The student's scores on ``goals`` (one pose sampled per goal, ``seed``, held by the
    servos of the ``ArmReach3D-v0`` ``copies`` for the episode; their first resets seeded
    ``HELD_OUT_SEED + k``) and its episodes. ``analytic_success``: the forward kinematics of
    the commanded pose (the float32 action as the env receives it) within the radius."""
    actions = arm.normalize(student.sample_poses(goals, seed=seed)).astype(np.float32)
    played = play(copies, len(goals), lambda i, _: actions[i], arm_outcome, HELD_OUT_SEED, goals)
    tools = arm.tool_position(arm.denormalize(actions))
    analytic = np.linalg.norm(tools - goals, axis=1) <= FETCH_DISTANCE_THRESHOLD
    return {**played.scores(), "analytic_success": float(analytic.mean())}, played


# --- summary, figure, table -------------------------------------------------------------------


def _label(name: str) -> str:
    """``"untrained_student_arm4"`` -> ``"untrained student arm4"``, and so on."""
    return name.replace("sac_her_scratch", "SAC+HER scratch").replace("_", " ")


def make_figure(figs: dict, summary: dict, out: Path) -> Path:
    """Per arm, the first seed's students' reached points against their held-out goals (its
    run's ``"figure"`` entry) from above (x, y) and from the side (x, z), a line from each goal
    to the point reached; and every model's success over the seeds."""
    plt = pyplot()
    held = np.asarray(figs["held"])
    arms = list(figs["students"])
    fig = plt.figure(figsize=(5 * len(arms) + 6, 10))
    grid = fig.add_gridspec(2, len(arms) + 1, width_ratios=[1] * len(arms) + [1.3])
    centre, half = np.array(FETCH_INITIAL_GRIPPER_XPOS), FETCH_TARGET_RANGE
    for j, arm_name in enumerate(arms):
        drawn = figs["students"][arm_name]
        reached, success = np.asarray(drawn["reached"]), np.asarray(drawn["success"], dtype=bool)
        rate = summary[f"student_{arm_name}"]["success"]["mean"]
        for row, (axis, axis_name) in enumerate(((1, "y"), (2, "z"))):
            ax = fig.add_subplot(grid[row, j])
            corner = (centre[0] - half, centre[axis] - half)
            ax.add_patch(
                plt.Rectangle(corner, 2 * half, 2 * half, fill=False, ls="--", color="0.5")
            )
            for goal, point in zip(held, reached, strict=True):
                ax.plot([goal[0], point[0]], [goal[axis], point[axis]], "-", lw=0.6, color="0.6")
            ax.plot(held[:, 0], held[:, axis], "x", ms=4, color="tab:red", label="goal")
            for mask, colour, label in (
                (success, "tab:green", "within 5 cm"),
                (~success, "k", "missed"),
            ):
                ax.plot(reached[mask, 0], reached[mask, axis], ".", ms=4, color=colour, label=label)
            ax.set_aspect("equal")
            # The goal box with a margin, widened to the points reached (up to 0.6 m out)
            low = np.minimum(centre - half - 0.1, np.maximum(reached.min(0), centre - 0.6))
            high = np.maximum(centre + half + 0.1, np.minimum(reached.max(0), centre + 0.6))
            ax.set_xlim(low[0], high[0])
            ax.set_ylim(low[axis], high[axis])
            ax.set_xlabel("x (m)")
            ax.set_ylabel(f"{axis_name} (m)")
            view = "from above" if row == 0 else "from the side"
            ax.set_title(
                f"{arm_name} ({drawn['n_joints']} joints) {view}: success {rate:.2f}", fontsize=9
            )
            if j == 0 and row == 0:
                ax.legend(fontsize=7, loc="lower left")
    ax = fig.add_subplot(grid[:, -1])
    means, stds = mean_bars(
        ax, summary, "success", [_label(n) for n in summary], color="0.6", capsize=3
    )
    for i, (m, sd) in enumerate(zip(means, stds, strict=True)):
        ax.text(i, m + sd + 0.02, f"{m:.2f}", ha="center", fontsize=7)
    ax.tick_params(axis="x", labelsize=7, labelrotation=70)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("success rate (within 0.05 m at the episode's end)")
    ax.set_title(
        "Success on the held-out goals (expert in FetchReach-v4;\n"
        "students: sampled pose held 50 steps; SAC+HER: acting every step)",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, out / "coachgan_fetch.png", dpi=100)


def print_results(summary: dict) -> None:
    """Per model: success mean ± std over the seeds, its ratio to the expert's, median error
    and training seconds."""
    print()
    print_table(
        [
            ("model", "<30"),
            ("success", ">13"),
            ("vs expert", ">10"),
            ("median err m", ">13.4f"),
            ("train s", ">9.1f"),
        ],
        (
            (
                name,
                f"{row['success']['mean']:.3f}±{row['success']['std']:.3f}",
                "" if name == "expert" else f"{row['success_vs_expert']:.2f}",
                row["median_error_m"]["mean"],
                row["train_seconds"]["mean"],
            )
            for name, row in summary.items()
        ),
    )


def main() -> None:
    parser = study_parser(__doc__)
    add_out(parser)
    add_seed_count(parser, default=1, help="how many seeds")
    add_preset(parser, PRESETS, default="default")
    add_preset_overrides(parser, TEACHER_STUDENT_OVERRIDES)
    add_expert_from(parser, "the expert's scores and ISV dataset (same preset)")
    add_sweep_options(parser)
    args = parser.parse_args()
    start = time.perf_counter()
    preset, seeds, expert_from = preset_and_expert_from(parser, args, PRESETS)
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)

    runs = [
        Run(
            f"seed{seed}",
            run_seed,
            dict(seed=seed, preset=asdict(preset), out=str(args.out), expert_from=expert_from),
        )
        for seed in seeds
    ]
    finished = list(run_grid(runs, args.out, SweepOptions.from_args(args)).values())
    figure = finished[0]["figure"]
    per_seed = [{k: v for k, v in result.items() if k != "figure"} for result in finished]
    summary = summarize(per_seed)
    settings = {
        "preset": asdict(preset),
        "student_arms": list(STUDENT_ARMS),
        "success": {
            "radius_m": FETCH_DISTANCE_THRESHOLD,
            "held_out_goals": f"{preset.held_out} goals drawn by {EXPERT_ENV_ID} (first resets "
            f"seeded {HELD_OUT_SEED} + k): initial gripper position + uniform(-0.15, 0.15) m",
            "expert": f"{EXPERT_ENV_ID}'s is_success after the last of its 50 steps",
            "student": f"sampled pose held 50 steps in {STUDENT_ENV_ID}: is_success at the end",
            "baseline": "deterministic policy acting every step: is_success at the end",
        },
        "expert_algorithm": {
            "algo": "SAC",
            "env": EXPERT_ENV_ID,
            "vec_normalize": VEC_NORMALIZE_KWARGS,
            **SAC_HER_KWARGS,
        },
        "baseline": (
            f"SAC + HER with the expert's settings on each arm's {STUDENT_ENV_ID} (sparse reward) "
            "as a GoalEnv (GoalArmReach3D), trained for the seconds of that arm's transfer "
            "(ISV dataset + teacher + student)"
        ),
    }
    transfer_seconds = {
        step: stats(s["seconds"][step] for s in per_seed) for step in ("isv_dataset", "teacher")
    }
    for arm_name in STUDENT_ARMS:
        transfer_seconds[arm_name] = stats(
            s["extra"]["transfer_seconds"][arm_name] for s in per_seed
        )
    payload = study_payload(
        settings, {**summary, "transfer_seconds": transfer_seconds}, per_seed, torch_threads=1
    )
    write_json(args.out / "results.json", payload)
    path = make_figure(figure, summary, args.out)
    print_results(summary)
    # Kept runs (from an earlier command) took no time in this one: only a fresh sweep adds up.
    print_stage_times([s["extra"]["stage_seconds"] for s in per_seed], time.perf_counter() - start)
    print(f"wrote {args.out / 'results.json'} and {path}")


if __name__ == "__main__":
    main()
