"""Milliseconds per generator step of a teacher (on 1800 random pairs) with one setting changed,
three repeats interleaved in one process; the ratio of each setting's fastest to today's."""

import time

import numpy as np
import torch

from coachgan_sb3 import ConditionalWGANGP

torch.set_num_threads(1)
rng = np.random.default_rng(0)
conditions = rng.normal(size=(1800, 5)).astype(np.float32)
samples = rng.normal(size=(1800, 2)).astype(np.float32)
settings = {
    "base": {},
    "batch128": {"batch_size": 128},
    "h96": {"hidden": (96, 96)},
    "h64": {"hidden": (64, 64)},
    "ncrit3": {"n_critic": 3},
}
ms = {name: [] for name in settings}
for _ in range(3):
    for name, kwargs in settings.items():
        teacher = ConditionalWGANGP(5, 2, **kwargs)
        teacher.fit(conditions, samples, 5)  # warm-up
        start = time.perf_counter()
        teacher.fit(conditions, samples, 60)
        ms[name].append((time.perf_counter() - start) / 60 * 1000)
for name, values in ms.items():
    ratio = min(values) / min(ms["base"])
    print(name, [f"{v:.1f}" for v in values], f"ratio {ratio:.2f}")
