import time, numpy as np, torch
torch.set_num_threads(1)
from coachgan_sb3.coachgan.tennis.expert import make_tennis_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv
import sys
venv = make_tennis_vec_env(8, 0, 4)
venv.reset()
rng=np.random.default_rng(0)
acts=rng.uniform(-1,1,size=(5120,8,4)).astype(np.float32)
s=time.perf_counter()
for a in acts: venv.step(a)
print('dummy env-only s for 40960 steps', time.perf_counter()-s)
