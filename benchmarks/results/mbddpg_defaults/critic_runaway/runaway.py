"""The critic's run in a ModelBasedDDPG run's ``progress.csv``: every 250 env steps the policy
correction's mean absolute size, the critic's and the actor's losses, the share of saturated
actor outputs, the rollout return and the last evaluation.

    python benchmarks/results/mbddpg_defaults/critic_runaway/runaway.py FOLDER/.../progress.csv
"""

import csv
import sys

COLUMNS = {
    "train/policy_correction": "correction",
    "train/critic_loss": "critic loss",
    "train/actor_loss": "actor loss",
    "train/actor_saturated": "saturated",
    "rollout/ep_rew_mean": "rollout",
    "eval/mean_reward": "eval",
}


def rows(path: str, every: int = 250):
    """(env steps, the columns' values as text) every ``every`` steps of the training rows."""
    last, evaluation = -every, ""
    with open(path) as f:
        for row in csv.DictReader(f):
            evaluation = row.get("eval/mean_reward") or evaluation
            steps = int(float(row.get("time/total_timesteps") or 0))
            if row.get("train/critic_loss") and steps // every > last // every:
                last = steps
                values = {**row, "eval/mean_reward": evaluation}
                yield steps, [f"{float(values[c]):.3g}" if values.get(c) else "" for c in COLUMNS]


for path in sys.argv[1:]:
    print(path)
    print("steps", *COLUMNS.values(), sep="\t")
    for steps, values in rows(path):
        print(steps, *values, sep="\t")
