"""The CoachGAN tennis study: expert, ISV dataset, teachers, three students, baselines, figures.

For every seed: train the 4-joint PPO expert on Tennis2D (pose control), record its ISV
dataset, train the teacher (conditional WGAN-GP on bat positions at contact) and the rebound
teacher (on rebound velocities predicted from bat positions by the mean of three predictors
fitted on held-bat replays of the expert's contacts and on bat positions that miss the ball,
far from its path and just beside it), then train 5-joint students with the three ISV maps of
the paper (actual kinematics, approximated kinematics, ball rebound speed), none of which ever
steps its env. Compared with the untrained student and the fake-expert generator (its bat
positions reached by the expert's arm); with ``--baselines`` (on in the full preset) also with
a student trained by distance to the fake expert's ISV (the alternative the paper set aside),
one trained on the normalised eq. 3 loss and PPO trained from scratch on the 5-joint arm for as
long as the transfer took.

Every model is scored on the same 500 held-out launches: one pose per launch (sampled), arm
held, ball flown (paper Figure 11); the balls are then played out for the wall accuracy.
Writes ``OUT/results.json``, ``OUT/fig6_adversarial_losses.png``, ``OUT/fig7_teacher_map.png``,
``OUT/fig8_solutions.png`` (the first seed's models) and ``OUT/fig11_interception.png``. The seeds
are the runs of a sweep (:mod:`benchmarks.sweep`): one seed runs in this process, with a worker
process for what can go beside the expert, the teacher and the kinematic students; several run
side by side as one-CPU Ray tasks (``--serial``: one after another, each with its worker), each
kept in ``OUT/runs/`` as it finishes. ``--expert-from RUN`` takes each seed's expert and ISV
dataset from an earlier run's ``--out`` folder instead of training them (the same seed gave
them, so everything after them is what that run would compute with the new settings): a
teacher or student setting is tried on many seeds without training their experts again.
Usage::

    python -m benchmarks.coachgan_transfer --out runs/transfer            # small, 3-6 min
    python -m benchmarks.coachgan_transfer --out runs/study --preset full  # 3 seeds, ~50 min
    python -m benchmarks.coachgan_transfer --out runs/steps500 --expert-from runs/transfer \
        --teacher-steps 500
"""

from __future__ import annotations

import json
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from benchmarks.callbacks import TimeBudget
from benchmarks.figures import mean_bars, pyplot, save_figure
from benchmarks.harness import (
    TEACHER_STUDENT_OVERRIDES,
    StageClock,
    add_expert_from,
    add_out,
    add_preset,
    add_preset_overrides,
    add_seed_count,
    aggregate,
    checked_expert_from,
    preset_overrides,
    print_model_table,
    print_stage_times,
    study_parser,
    study_payload,
    timed,
    write_json,
)
from benchmarks.sweep import (
    Run,
    SweepOptions,
    add_sweep_options,
    in_one_cpu_task,
    run_grid,
    second_core,
)
from coachgan_envs import ArmSpec, Court, LaunchRanges, Tennis2DEnv, max_episode_steps
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.tennis.interception import ball_paths
from coachgan_sb3 import (
    AnalyticFK,
    CoachGANStudent,
    ISVChain,
    LearnedFK,
    ReboundEnsemble,
    ReboundPredictor,
)
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.teacher import Teacher, TeacherEnsemble, fit_teachers
from coachgan_sb3.coachgan.tennis.evaluation import (
    fake_expert_poses,
    first_action_poses,
    interception_score,
    play_policy,
    score_held_poses,
)
from coachgan_sb3.coachgan.tennis.expert import make_tennis_vec_env, train_expert
from coachgan_sb3.coachgan.tennis.isv_data import held_bat_rebounds, record_isv
from coachgan_sb3.coachgan.tennis.isv_maps import near_misses

STUDENT_JOINTS = 5
EXPERT_JOINTS = 4
HELD_OUT_SEED = 12_345
#: The rebound teacher's starts are seeded apart from the kinematic teacher's.
REBOUND_TEACHER_SEED_OFFSET = 50
#: The rebound predictor's members are seeded this far apart.
REBOUND_MEMBER_SEED_STRIDE = 1000


@dataclass(frozen=True)
class Preset:
    seeds: int
    expert_steps: int
    isv_episodes: int
    teacher_steps: int
    student_steps: int
    teacher_members: int = 3
    rebound_members: int = 3
    held_out: int = 500
    baselines: bool = True


PRESETS = {
    "smoke": Preset(
        seeds=1,
        expert_steps=40_960,
        isv_episodes=400,
        teacher_steps=20,
        student_steps=20,
        teacher_members=2,
        rebound_members=2,
        held_out=50,
    ),
    # The README's main job: the full preset's expert and students, with a smaller ISV dataset
    # and teacher runs, and without the baselines. Students of 1500 steps had not converged: on
    # seed 7 the actual-kinematics student reached 0.932, the same start 0.966 at 3000 steps.
    # Teacher starts of 1000 steps hold every student goal on ten seeds, as 1500 did; 750 and
    # 500 did not (seed 7: rebound speed 0.88x the expert; seed 1: actual kinematics 0.93x).
    "small": Preset(
        seeds=1,
        expert_steps=800_000,
        isv_episodes=2000,
        teacher_steps=1000,
        student_steps=3000,
        baselines=False,
    ),
    "full": Preset(
        seeds=3, expert_steps=800_000, isv_episodes=4000, teacher_steps=2000, student_steps=3000
    ),
}


def in_worker(fn, *args, **kwargs):
    """``timed(fn, *args, **kwargs)`` with torch on one thread, in a worker process (the second
    core) or in this one (a sweep's task has one core)."""
    torch.set_num_threads(1)
    return timed(fn, *args, **kwargs)


def fit_in_worker(model: torch.nn.Module, torch_seed: int, *args, **kwargs):
    """:func:`in_worker` of ``model.fit(*args, **kwargs)`` after seeding torch with
    ``torch_seed``, the caller's torch random state left as it was; returns the fitted model,
    what ``fit`` returned and its seconds."""
    with torch.random.fork_rng():
        torch.manual_seed(torch_seed)
        result, seconds = in_worker(model.fit, *args, **kwargs)
    return model, result, seconds


def fit_rebound_member(
    rebounds: ISVDataset, seed: int, near: bool = True
) -> tuple[ReboundPredictor, dict[str, float]]:
    """A :class:`ReboundPredictor` fitted on the expert's held-bat ``rebounds``
    (:func:`held_bat_rebounds`), on far misses and, with ``near``, on as many near-miss draws
    (:func:`near_misses`, the expert's contact poses perturbed); its weights, misses and
    batches seeded ``seed``. With its fit report."""
    misses = None
    if near:
        misses = near_misses(
            ArmSpec.default(EXPERT_JOINTS),
            rebounds.condition,
            rebounds.contact_joint_angles,
            np.random.default_rng(seed),
            len(rebounds),
        )
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        predictor = ReboundPredictor()
    report = predictor.fit(
        rebounds.condition,
        rebounds.bat_position,
        rebounds.rebound_velocity,
        seed=seed,
        misses=misses,
    )
    return predictor, {**report, "near_misses": 0 if misses is None else len(misses[0])}


def fit_rebound_predictor(
    rebounds: ISVDataset, seed: int, near: bool = True, members: int = 3
) -> tuple[ReboundEnsemble, dict[str, float]]:
    """A :class:`ReboundEnsemble` of ``members`` :func:`fit_rebound_member` s, member ``k``
    seeded ``seed + 1000 k``; with the members' mean fit report."""
    fitted = [
        fit_rebound_member(rebounds, seed + REBOUND_MEMBER_SEED_STRIDE * k, near)
        for k in range(members)
    ]
    reports = [report for _, report in fitted]
    mean = {key: float(np.mean([r[key] for r in reports])) for key in reports[0]}
    return ReboundEnsemble([p for p, _ in fitted]), {**mean, "members": members}


def student_env() -> gym.Env:
    """The students' env: the 5-joint arm in pose control (never stepped)."""
    return gym.make("Tennis2D-v0", n_joints=STUDENT_JOINTS, control="pose")


def train_student(
    teacher: Teacher,
    isv_map: torch.nn.Module,
    steps: int,
    seed: int,
    path: Path,
    loss: str = "wgan",
    progress: bool = False,
) -> tuple[CoachGANStudent, float]:
    """A 5-joint student taught by ``teacher`` through ``isv_map`` for ``steps`` steps (0: the
    untrained student), saved to ``path``; with its training seconds. Built just before it
    learns, so its draws depend on ``seed`` only, not on the students trained before it or on
    the process it trains in."""
    model = CoachGANStudent(
        "MlpPolicy", student_env(), teacher=teacher, isv_map=isv_map, loss=loss, seed=seed
    )
    seconds = timed(model.learn, steps, progress_bar=progress)[1] if steps else 0.0
    model.save(path)
    return model, seconds


def rebound_transfer(data: ISVDataset, seed: int, preset: Preset, artifacts: Path) -> dict:
    """The rebound configuration from the expert's contacts ``data``: held-bat replays, the
    rebound predictor (:func:`fit_rebound_predictor`), its teacher and the student taught
    through it (saved as ``artifacts/rebound_teacher.pt`` and ``student_rebound_speed.zip``).
    Returns the predictor's fit report and the seconds of each part."""
    seconds = {}
    rebounds, seconds["rebound_replays"] = timed(held_bat_rebounds, data, EXPERT_JOINTS)
    (predictor, report), seconds["rebound_predictor"] = timed(
        fit_rebound_predictor, rebounds, seed, members=preset.rebound_members
    )
    teacher, seconds["rebound_teacher"] = timed(
        fit_teachers,
        rebounds.condition,
        rebounds.bat_position,
        preset.teacher_steps,
        preset.teacher_members,
        seed + REBOUND_TEACHER_SEED_OFFSET,
        isv_transform=predictor,
    )
    teacher.save(artifacts / "rebound_teacher.pt")
    isv_map = ISVChain(AnalyticFK(ArmSpec.default(STUDENT_JOINTS)), predictor)
    _, seconds["rebound_speed"] = train_student(
        teacher, isv_map, preset.student_steps, seed, artifacts / "student_rebound_speed.zip"
    )
    return {"predictor_report": report, "seconds": seconds}


def expert_files(folder: Path) -> tuple[Path, Path, Path]:
    """Where a seed's folder keeps its expert, the expert's observation statistics and its ISV
    dataset (written by :func:`run_seed`, read by ``--expert-from``)."""
    return folder / "expert_ppo.zip", folder / "expert_vecnormalize.pkl", folder / "isv_dataset.npz"


def missing_saved_expert(run: Path, seed: int) -> list[Path]:
    """The files ``--expert-from run`` needs for ``seed`` that ``run`` lacks: the seed's
    :func:`expert_files` and its run's record."""
    needed = [*expert_files(run / f"seed{seed}"), run / "runs" / f"seed{seed}.json"]
    return [path for path in needed if not path.is_file()]


def load_saved_expert(run: Path, seed: int) -> tuple[PPO, ISVDataset, dict]:
    """Seed ``seed``'s expert (its observation statistics frozen), ISV dataset and its run's
    record (``seconds`` and ``extra``) from ``run``, the ``--out`` folder of an earlier run."""
    model, statistics, dataset = expert_files(run / f"seed{seed}")
    venv = VecNormalize.load(str(statistics), make_tennis_vec_env(1, seed, EXPERT_JOINTS))
    venv.training = False
    expert = PPO.load(model, env=venv)
    record = json.loads((run / "runs" / f"seed{seed}.json").read_text())["result"]
    return expert, ISVDataset.load(dataset), record


def run_seed(
    seed: int,
    preset: dict,
    out: str,
    figures: bool,
    expert_from: str | None = None,
    progress: bool = False,
) -> dict:
    """One seed of the study (a run of the sweep, ``preset`` a :class:`Preset` as a dict): its
    results, seconds and extras; with ``figures`` it also draws the figures of its models
    (the study's first seed). With ``expert_from`` (the folder of an earlier run) the expert
    and its ISV dataset are that run's, their seconds and steps as it recorded them."""
    preset = Preset(**preset)
    out = Path(out)
    artifacts = out / f"seed{seed}"
    artifacts.mkdir(parents=True, exist_ok=True)
    saved = None if expert_from is None else Path(expert_from)
    with (artifacts / "log.txt").open("w") as log_file, second_core() as worker:

        def log(msg: str) -> None:
            print(msg, flush=True)
            log_file.write(msg + "\n")
            log_file.flush()

        # Progress bars of tasks running side by side would garble each other
        progress = progress and not in_one_cpu_task()
        result, models = _run_seed(seed, preset, progress, log, artifacts, worker, saved)
    if figures:
        make_seed_figures(models, out)
    return result


def _run_seed(
    seed: int,
    preset: Preset,
    progress: bool,
    log,
    artifacts: Path,
    worker: Executor,
    saved: Path | None,
) -> tuple[dict, dict]:
    """One seed of the study; what does not wait on each other shares the two cores: the
    learned kinematics (in ``worker``) with the expert, then the rebound side (predictor,
    teacher and student, :func:`rebound_transfer`) with the expert's scoring, the teacher and
    the kinematic students."""
    torch.manual_seed(seed)
    held = LaunchRanges().sample(np.random.default_rng(HELD_OUT_SEED), preset.held_out)
    arm4, arm5 = ArmSpec.default(EXPERT_JOINTS), ArmSpec.default(STUDENT_JOINTS)
    env4 = Tennis2DEnv(n_joints=EXPERT_JOINTS, control="pose")
    env5 = Tennis2DEnv(n_joints=STUDENT_JOINTS, control="pose")
    results, seconds, extra = {}, {}, {}
    clock = StageClock()

    # Needs nothing but the student's arm, so it learns while the expert does
    learned_fk_job = worker.submit(fit_in_worker, LearnedFK(arm5), seed, seed=seed)
    if saved is None:
        log(f"[seed {seed}] expert: PPO, up to {preset.expert_steps} steps (to validation 0.98)")
        with clock("expert: PPO (learned FK beside)"):
            expert, seconds["expert"] = timed(
                train_expert,
                preset.expert_steps,
                seed=seed,
                n_joints=EXPERT_JOINTS,
                progress_bar=progress,
            )
        extra["expert_steps"] = int(expert.num_timesteps)
        log(f"[seed {seed}] ISV dataset: {preset.isv_episodes} episodes")
        with clock("ISV dataset"):
            dataset, seconds["isv_dataset"] = timed(
                record_isv, expert, preset.isv_episodes, seed=seed + 1
            )
    else:
        log(f"[seed {seed}] expert and ISV dataset: loaded from {saved}")
        with clock("expert and ISV dataset: loaded"):
            expert, dataset, record = load_saved_expert(saved, seed)
        for key in ("expert", "isv_dataset"):
            seconds[key] = record["seconds"][key]
        extra.update(expert_from=str(saved), expert_steps=record["extra"]["expert_steps"])
    with clock("ISV dataset"):
        data = dataset.intercepted_only()
        extra["isv_rows"] = {"episodes": len(dataset), "intercepted": len(data)}
        model_path, statistics_path, dataset_path = expert_files(artifacts)
        expert.save(model_path)
        expert.get_env().save(str(statistics_path))
        dataset.save(dataset_path)

    # The rebound side (predictor, teacher, student) needs only the contacts, so it runs on
    # the second core while this one teaches and trains the kinematic students.
    log(
        f"[seed {seed}] rebound predictor ({preset.rebound_members} members), teacher and "
        "student beside the kinematic teacher and students"
    )
    with clock("rebound side (here only in a one-CPU task)"):
        rebound_job = worker.submit(in_worker, rebound_transfer, data, seed, preset, artifacts)
    with clock("expert: scoring (rebound side beside)"):
        wrapped = NormalizedPolicy(expert)
        played = play_policy(wrapped, env4, held)
        results["expert"] = {
            **played,
            "held_pose_interception": interception_score(
                arm4, first_action_poses(wrapped, env4, held), held
            ),
        }
    log(f"  expert ({extra['expert_steps']} steps): {results['expert']}")

    log(
        f"[seed {seed}] teacher: {preset.teacher_members} starts x {preset.teacher_steps} steps "
        f"each on {len(data)} contacts"
    )
    with clock("teacher (rebound side beside)"):
        teacher, seconds["teacher"] = timed(
            fit_teachers,
            data.condition,
            data.bat_position,
            preset.teacher_steps,
            preset.teacher_members,
            seed,
        )
        extra["teacher_calibration"] = teacher.calibration
        teacher.save(artifacts / "teacher.pt")
        learned_fk, extra["learned_fk_error_m"], seconds["learned_fk"] = learned_fk_job.result()

    kinematic = {
        "untrained_student": (AnalyticFK(arm5), "wgan", 0),
        "actual_kinematics": (AnalyticFK(arm5), "wgan", preset.student_steps),
        "approximated_kinematics": (learned_fk, "wgan", preset.student_steps),
    }
    if preset.baselines:
        kinematic["distance_to_fake_expert"] = (AnalyticFK(arm5), "distance", preset.student_steps)
        kinematic["normalized_loss_eq3"] = (AnalyticFK(arm5), "normalized", preset.student_steps)
    students = {}
    for name, (isv_map, loss, steps) in kinematic.items():
        log(f"[seed {seed}] student {name}: {steps} steps")
        with clock("students: training (rebound side beside)"):
            students[name], seconds[name] = train_student(
                teacher, isv_map, steps, seed, artifacts / f"student_{name}.zip", loss, progress
            )

    with clock("waiting for the rebound side"):
        rebound = rebound_job.result()[0]
    seconds.update(rebound["seconds"])
    extra["rebound_predictor"] = rebound["predictor_report"]
    log("  rebound side: " + ", ".join(f"{k} {v:.1f} s" for k, v in rebound["seconds"].items()))
    students["rebound_speed"] = CoachGANStudent.load(
        artifacts / "student_rebound_speed.zip", env=student_env()
    )
    # Scored in the paper's order, the baselines last
    order = ["untrained_student", "actual_kinematics", "approximated_kinematics", "rebound_speed"]
    students = {name: students[name] for name in order + [n for n in students if n not in order]}
    for name, model in students.items():
        with clock("students, fake expert: scoring"):
            results[name] = score_held_poses(arm5, env5, model.sample_poses(held, seed=seed), held)
        log(f"  {name}: {results[name]}")

    with clock("students, fake expert: scoring"):
        results["fake_expert_generator"] = score_held_poses(
            arm4, env4, fake_expert_poses(teacher, arm4, held, seed), held
        )
    seconds["fake_expert_generator"] = seconds["teacher"]

    transfer = seconds["isv_dataset"] + seconds["teacher"] + seconds["actual_kinematics"]
    extra["transfer_seconds"] = transfer
    if preset.baselines:
        log(f"[seed {seed}] PPO from scratch on {STUDENT_JOINTS} joints for {transfer:.0f} s")
        with clock("baseline: PPO from scratch"):
            scratch, seconds["ppo_scratch_5_joints"] = timed(
                train_expert,
                10**9,
                seed=seed,
                n_joints=STUDENT_JOINTS,
                callback=TimeBudget(transfer),
                progress_bar=False,
                target_interception=None,  # for the whole of the transfer's time
            )
            extra["ppo_scratch_steps"] = int(scratch.num_timesteps)
            wrapped5 = NormalizedPolicy(scratch)
            results["ppo_scratch_5_joints"] = {
                **play_policy(wrapped5, env5, held),
                "held_pose_interception": interception_score(
                    arm5, first_action_poses(wrapped5, env5, held), held
                ),
            }
        log(f"  ppo_scratch_5_joints: {results['ppo_scratch_5_joints']}")

    figures = {
        "teacher": teacher,
        "students": students,
        "expert": wrapped,
        "held": held,
    }
    extra["stage_seconds"] = clock.seconds
    return {"results": results, "seconds": seconds, "extra": extra}, figures


def _expert_contact(expert, env: Tennis2DEnv, condition: np.ndarray) -> np.ndarray:
    """Where the expert's bat is when it intercepts this ball (NaN if it misses)."""
    obs, _ = env.reset(options={"condition": condition})
    info = {}
    for _ in range(max_episode_steps(env)):
        obs, _, terminated, _, info = env.step(expert.predict(obs)[0])
        if terminated:
            break
    return info["bat_position"] if info["intercepted"] else np.full(2, np.nan)


def _shown_launches(expert, env: Tennis2DEnv, held: np.ndarray, n: int = 2, tries: int = 50):
    """The first ``n`` held-out launches the expert intercepts, with its bat at contact; the
    first launches (bat NaN: "expert missed") where it intercepts fewer of the first ``tries``."""
    contacts = [(c, _expert_contact(expert, env, c)) for c in held[:tries]]
    hits = [(c, bat) for c, bat in contacts if np.all(np.isfinite(bat))]
    return (hits + [pair for pair in contacts if not np.all(np.isfinite(pair[1]))])[:n]


def _mark_expert(ax, bat: np.ndarray, **style) -> None:
    """The expert's bat at contact, or a note that the expert missed this ball."""
    if np.all(np.isfinite(bat)):
        ax.plot(*bat, **style)
    else:
        ax.text(0.02, 0.95, "expert missed this ball", transform=ax.transAxes, va="top")


def make_seed_figures(figs: dict, out: Path) -> None:
    """Figures 6-8 of the paper from one seed's teacher, expert and students."""
    plt = pyplot()
    teacher, held = figs["teacher"], figs["held"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    members = teacher.members if isinstance(teacher, TeacherEnsemble) else [teacher]
    for k, member in enumerate(members):  # one line style per start of the teacher
        h, style = member.history, ("-", "--", ":", "-.")[k % 4]
        for key, label, colour in (
            ("critic_loss", "critic loss", "C0"),
            ("generator_loss", "generator loss", "C1"),
            ("wasserstein", "Wasserstein estimate", "C2"),
        ):
            ax.plot(h["step"], h[key], style, color=colour, label=None if k else label)
    ax.set_xlabel(f"generator step ({len(members)} teacher starts: one line style each)")
    ax.legend()
    ax.set_title("Teacher adversarial losses (cf. paper Fig. 6)")
    fig.tight_layout()
    save_figure(fig, out / "fig6_adversarial_losses.png", dpi=120)

    court = Court()
    env4 = Tennis2DEnv(n_joints=EXPERT_JOINTS, control="pose")
    shown = _shown_launches(figs["expert"], env4, held)
    xs, ys = np.meshgrid(np.linspace(0.8, 4.2, 140), np.linspace(0.0, 2.2, 90))
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, (c, bat) in zip(axes, shown, strict=True):
        ct = torch.as_tensor(np.repeat(c[None], len(grid), 0), dtype=torch.float32)
        with torch.no_grad():
            score = teacher.score(ct, torch.as_tensor(grid, dtype=torch.float32)).numpy()
        score = (score - score.min()) / (score.max() - score.min())
        ax.pcolormesh(xs, ys, score.reshape(xs.shape), cmap="viridis", shading="auto")
        path = ball_paths(c[None], court, 400)[:, 0]
        ax.plot(path[:, 0], path[:, 1], "w--", lw=1, label="ball path")
        _mark_expert(
            ax, bat, marker="o", ls="", color="lime", mec="k", label="expert bat at contact"
        )
        ax.set_xlim(0.8, 4.2)
        ax.set_ylim(0, 2.2)
        ax.set_aspect("equal")
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle("Normalised teacher evaluation of bat positions for two balls (cf. Fig. 7)")
    fig.tight_layout()
    save_figure(fig, out / "fig7_teacher_map.png", dpi=120)

    arm5 = ArmSpec.default(STUDENT_JOINTS)
    c, bat = shown[0]
    fig, ax = plt.subplots(figsize=(7, 4))
    path = ball_paths(c[None], court, 400)[:, 0]
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1, label="ball path")
    colours = {
        "untrained_student": "0.6",
        "actual_kinematics": "tab:blue",
        "approximated_kinematics": "tab:orange",
        "rebound_speed": "tab:green",
    }
    for name, colour in colours.items():
        q = figs["students"][name].sample_poses(np.repeat(c[None], 2048, 0), seed=1)
        pos = arm5.tool_position(q)
        ax.scatter(pos[:, 0], pos[:, 1], s=2, alpha=0.3, color=colour, label=name)
    _mark_expert(ax, bat, marker="*", ls="", ms=14, color="lime", mec="k", label="expert")
    ax.set_aspect("equal")
    ax.set_xlim(0.5, 4.2)
    ax.set_ylim(0, 2.2)
    legend = ax.legend(fontsize=7)
    for handle in legend.legend_handles:  # scatter dots readable in the legend, the star as is
        if hasattr(handle, "set_sizes"):
            handle.set_sizes([20])
    ax.set_title("2048 sampled student bat positions for one ball (cf. Fig. 8 and 10)")
    fig.tight_layout()
    save_figure(fig, out / "fig8_solutions.png", dpi=120)


def make_summary_figure(summary: dict, out: Path) -> None:
    """Figure 11 of the paper: every model's interception and training time over the seeds."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    mean_bars(a1, summary, "interception", color="tab:blue")
    a1.set_ylabel("interception (500 launches)")
    a1.set_ylim(0, 1)
    mean_bars(a2, summary, "train_seconds", error_bars=False, color="tab:gray")
    a2.set_ylabel("training time (s)")
    a2.set_yscale("log")
    for ax in (a1, a2):
        ax.tick_params(axis="x", rotation=60, labelsize=7)
    fig.suptitle("Interception performance and training time (cf. Fig. 11)")
    fig.tight_layout()
    save_figure(fig, out / "fig11_interception.png", dpi=120)


def main() -> None:
    parser = study_parser(__doc__)
    add_out(parser, default="runs/transfer")
    add_preset(parser, PRESETS, default="small")
    add_seed_count(parser, default=None, help="override the preset's number of seeds")
    parser.add_argument(
        "--baselines", action="store_true", help="also run the baselines (the full preset does)"
    )
    parser.add_argument("--no-progress", action="store_true")
    add_preset_overrides(parser, TEACHER_STUDENT_OVERRIDES)
    add_expert_from(parser, "the expert and ISV dataset")
    add_sweep_options(parser)
    args = parser.parse_args()
    overrides = preset_overrides(parser, args, TEACHER_STUDENT_OVERRIDES)
    start = time.perf_counter()
    torch.set_num_threads(1)  # small networks: one thread is fastest on a 2-core machine

    preset = PRESETS[args.preset]
    preset = replace(
        preset,
        seeds=preset.seeds if args.seeds is None else args.seeds,
        baselines=preset.baselines or args.baselines,
        **overrides,
    )
    seeds = range(args.first_seed, args.first_seed + preset.seeds)
    expert_from = checked_expert_from(parser, args.expert_from, seeds, missing_saved_expert)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [
        Run(
            f"seed{seed}",
            run_seed,
            dict(
                seed=seed,
                preset=asdict(preset),
                out=str(args.out),
                figures=seed == seeds[0],
                expert_from=expert_from,
            ),
            untracked=dict(progress=not args.no_progress),
        )
        for seed in seeds
    ]
    per_seed = list(run_grid(runs, args.out, SweepOptions.from_args(args)).values())
    clock = StageClock()
    with clock("results and figures"):
        summary = aggregate(per_seed, metrics=("interception",), details=True)
        payload = study_payload({"preset": asdict(preset)}, summary, per_seed, torch_threads=1)
        write_json(args.out / "results.json", payload)
        make_summary_figure(summary, args.out)
    print_model_table(summary, "interception")
    stages = [result["extra"]["stage_seconds"] for result in per_seed] + [clock.seconds]
    print_stage_times(stages, time.perf_counter() - start)
    print(f"wrote {args.out / 'results.json'} and the figures")


if __name__ == "__main__":
    main()
