"""Steps to the threshold per seed of ModelBasedDDPG with n-step returns in the critic's
targets: on the set with twin critics (``set/``, stopped after Reacher-v5's seeds 0 and 1), and
the screens of seeds 0 and 1 (``screens/``; a run that ran away or stalled was stopped, its
``progress.csv`` kept), against the defaults and DDPG (the folders beside this one).

    python benchmarks/results/mbddpg_defaults/n_step_returns/summary.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))
from steps_table import DDPG, DEFAULTS, listed, median, run_steps, steps  # noqa: E402

here = Path(__file__).parent
#: (folder, env, ``--mbddpg-kwargs``, seeds); the reward_reads_next_obs runs with
#: ``screens/reward_reads_next_obs.patch``
RUNS = [
    ("set", "Pendulum-v1", '{"n_steps": 3, "n_critics": 2}', (0, 1, 2, 3, 4)),
    ("set", "Reacher-v5", '{"n_steps": 3, "n_critics": 2}', (0, 1)),
    ("screens/reacher_n3_one_network", "Reacher-v5", '{"n_steps": 3}', (0, 1)),
    (
        "screens/reacher_n3_twin_normalized_actor",
        "Reacher-v5",
        '{"n_steps": 3, "n_critics": 2, "normalize_actor_input": true}',
        (0, 1),
    ),
    ("screens/n3_one_network", "InvertedDoublePendulum-v5", '{"n_steps": 3}', (0, 1)),
    (
        "screens/n3_one_network_no_correction",
        "InvertedDoublePendulum-v5",
        '{"n_steps": 3, "policy_correction": false}',
        (0, 1),
    ),
    ("screens/n3_twin", "InvertedDoublePendulum-v5", '{"n_steps": 3, "n_critics": 2}', (0, 1)),
    ("screens/twin_only", "InvertedDoublePendulum-v5", '{"n_critics": 2}', (0, 1)),
    ("screens/twin_only", "Pendulum-v1", '{"n_critics": 2}', (0, 1)),
    (
        "screens/reward_reads_next_obs",
        "InvertedDoublePendulum-v5",
        '{"reward_reads_next_obs": true}',
        (0, 1),
    ),
    (
        "screens/reward_reads_next_obs_n3_twin",
        "InvertedDoublePendulum-v5",
        '{"n_steps": 3, "n_critics": 2, "reward_reads_next_obs": true}',
        (0, 1),
    ),
]


print("| env | settings | steps to threshold, per seed | defaults, the same seeds | DDPG median |")
print("| --- | --- | --- | --- | ---: |")
for folder, env, kwargs, seeds in RUNS:
    defaults = [steps(DEFAULTS, env)[seed] for seed in seeds]
    mine = run_steps(here / folder, env, seeds)
    print(
        f"| {env} | `{kwargs}` | {listed(mine)} | "
        f"{listed(defaults)} | {median(steps(DDPG, env, 'DDPG')):.0f} |"
    )
