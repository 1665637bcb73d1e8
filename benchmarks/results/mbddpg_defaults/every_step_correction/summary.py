"""Steps to the threshold per seed of ModelBasedDDPG with n-step returns whose every replayed
action the policy correction prices (``screens/``, run with ``screens/every_step_correction.patch``,
where ``n_step_correction="every"`` computes what the code now does for ``n_steps > 1``; a run
that ran away or stuck was stopped, its ``progress.csv`` kept), against the first action's
correction alone (``../n_step_returns`` and ``screens/first_idp``), the defaults and DDPG. The
last column is the critic's largest logged loss (a runaway reaches 1e9 and more; the actor then
sits at its bounds) and the share of the actor's outputs past tanh's knee at the run's end.

    python benchmarks/results/mbddpg_defaults/every_step_correction/summary.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))
from steps_table import DDPG, DEFAULTS, listed, median, progress_rows, run_steps, steps  # noqa: E402

here = Path(__file__).parent / "screens"
n_step = Path(__file__).parents[1] / "n_step_returns"
TWIN = '{"n_steps": 3, "n_critics": 2}'
NORMALIZED = '{"n_steps": 3, "n_critics": 2, "normalize_actor_input": true}'
#: (folder, env, settings beside the every-step correction, seeds)
RUNS = [
    ("twin_pend", "Pendulum-v1", TWIN, (0, 1)),
    ("twin_s234", "Pendulum-v1", TWIN, (2, 3, 4)),
    ("twin", "Reacher-v5", TWIN, (0, 1)),
    ("twin_s234", "Reacher-v5", TWIN, (2, 3, 4)),
    ("twin_more", "PlanarReacher-v0-3links", TWIN, (0, 1)),
    ("twin_more", "InvertedPendulum-v5", TWIN, (0, 1)),
    ("twin", "InvertedDoublePendulum-v5", TWIN, (0, 1, 2, 3)),
    ("twin_idp4", "InvertedDoublePendulum-v5", TWIN, (4,)),
    ("twin_norm2", "Reacher-v5", NORMALIZED, (0, 1, 3)),
    ("twin_norm2", "InvertedDoublePendulum-v5", NORMALIZED, (0, 1, 3)),
    ("twin_norm", "InvertedDoublePendulum-v5", NORMALIZED, (2, 4)),
    (
        "twin_penalty",
        "InvertedDoublePendulum-v5",
        '{"n_steps": 3, "n_critics": 2, "saturation_penalty": 1.0}',
        (2, 4),
    ),
    ("twin_n5", "InvertedDoublePendulum-v5", '{"n_steps": 5, "n_critics": 2}', (0, 1)),
    ("one", "InvertedDoublePendulum-v5", '{"n_steps": 3}', (0, 1)),
]
#: The first action's correction alone with the same settings: (settings, env) -> (folder, seeds)
FIRST_ONLY = {
    (TWIN, "Pendulum-v1"): [(n_step / "set", (0, 1, 2, 3, 4))],
    (TWIN, "Reacher-v5"): [(n_step / "set", (0, 1, 2, 3))],
    (TWIN, "InvertedDoublePendulum-v5"): [
        (n_step / "screens" / "n3_twin", (0, 1)),
        (here / "first_idp", (2, 4)),
    ],
    (NORMALIZED, "Reacher-v5"): [(n_step / "screens" / "reacher_n3_twin_normalized_actor", (0, 1))],
}


def first_only(kwargs: str, env: str, seeds: tuple[int, ...]) -> list:
    by_seed = {}
    for folder, ran in FIRST_ONLY.get((kwargs, env), []):
        by_seed.update(zip(ran, run_steps(folder, env, ran), strict=True))
    return [by_seed.get(s, "not run") for s in seeds]


def health(folder: Path, env: str, seeds: tuple[int, ...]) -> str:
    """The critic's largest loss and the last share of saturated actor outputs, per seed."""
    out = []
    for seed in seeds:
        rows = [r for r in progress_rows(folder, env, seed) if r.get("train/critic_loss")]
        loss = max(float(r["train/critic_loss"]) for r in rows)
        out.append(f"{loss:.2g}, {float(rows[-1]['train/actor_saturated']):.2f}")
    return "; ".join(out)


print(
    "| env | settings | steps to threshold, per seed | the first action's correction alone "
    "| defaults | DDPG median | critic's largest loss, last saturated share |"
)
print("| --- | --- | --- | --- | --- | ---: | --- |")
for folder, env, kwargs, seeds in RUNS:
    defaults = [steps(DEFAULTS, env)[seed] for seed in seeds]
    first = first_only(kwargs, env, seeds)
    mine = run_steps(here / folder, env, seeds)
    print(
        f"| {env} | seeds {', '.join(map(str, seeds))}, `{kwargs}` | {listed(mine)} "
        f"| {listed(first)} | {listed(defaults)} | {median(steps(DDPG, env, 'DDPG')):.0f} "
        f"| {health(here / folder, env, seeds)} |"
    )
