"""The offset env of ``tests/test_mbddpg.py`` (a point x moved by 0.3 (a - 1), a in [0, 2],
rewarded -(x - 1)^2, beside a constant observation of 5): where x ends after 30 steps from
x(0) = ``reset(seed=100)``'s, for the actor on normalised and on raw observations, seeds 0-3,
1500 env steps, the defaults ([400, 300]) and [64, 64] networks. The target is x = 1; 10 is the
wall the raw actor drives it to when it sticks at a = 2.

    PYTHONPATH=.:tests python benchmarks/results/mbddpg_defaults/actor_normalization/offset_env.py
"""

import time

import torch
from test_mbddpg import OffsetObservationEnv

from coachgan_sb3 import ModelBasedDDPG

torch.set_num_threads(1)
print("normalize_actor_input seed net_arch final_x seconds")
for normalized in (True, False):
    for seed in range(4):
        for net_arch in ([64, 64], [400, 300]):
            start = time.perf_counter()
            env = OffsetObservationEnv()
            model = ModelBasedDDPG(
                "MlpPolicy",
                env,
                learning_starts=100,
                seed=seed,
                normalize_actor_input=normalized,
                policy_kwargs={"net_arch": net_arch},
            )
            model.learn(1500)
            obs, _ = env.reset(seed=100)
            for _ in range(30):
                obs, *_ = env.step(model.predict(obs)[0])
            seconds = time.perf_counter() - start
            print(normalized, seed, net_arch, round(env.x, 2), round(seconds, 1), flush=True)
