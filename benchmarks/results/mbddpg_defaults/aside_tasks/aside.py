"""One run of ModelBasedDDPG (its constructor's defaults) or DDPG on a task outside the
benchmark's five, with the shared settings of InvertedPendulum-v5's recipe (learning rate 1e-3,
batch 256, tau 0.005, gamma 0.99, Gaussian noise 0.1, [400, 300]): a check of the defaults on
tasks they were not chosen on, not a benchmark env (its threshold only names a level).

    PYTHONPATH=. python benchmarks/results/mbddpg_defaults/aside_tasks/aside.py \
        ENV ALGO SEED STEPS THRESHOLD [MBDDPG_KWARGS]

MBDDPG_KWARGS: JSON overriding ModelBasedDDPG's defaults, as the benchmark's --mbddpg-kwargs.
"""

import json
import sys
from dataclasses import replace

import torch

from benchmarks import mbddpg_setup, mbddpg_vs_ddpg

torch.set_num_threads(1)
env_id, algo = sys.argv[1], sys.argv[2]
seed, steps, threshold = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
mbddpg_kwargs = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
shared = mbddpg_setup.ENVS["InvertedPendulum-v5"]
mbddpg_setup.ENVS[env_id] = replace(
    shared, threshold=threshold, steps=steps, eval_freq=2000, gym_id=env_id
)
out = mbddpg_vs_ddpg.run(env_id, algo, seed, steps, 2000, 5, False, {}, mbddpg_kwargs)
print(json.dumps({"env": env_id, "algo": algo, "seed": seed, **out}))
