import sys, numpy as np, torch
torch.set_num_threads(1)
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_envs.tennis.interception import check_interception, tool_touches
from coachgan_sb3 import CoachGANStudent
import benchmarks.coachgan_transfer as st
run = sys.argv[1]
held = LaunchRanges().sample(np.random.default_rng(st.HELD_OUT_SEED), 500)
arm5 = ArmSpec.default(5)
m = CoachGANStudent.load(f"{run}/student_actual_kinematics.zip", env=st.student_env())
poses = m.sample_poses(held, seed=0)
res = check_interception(arm5, poses, held)
miss = np.flatnonzero(~res.intercepted)
tool = tool_touches(arm5, poses, held)
print("missed", len(miss), "contact", (res.contact_substep[miss] >= 0).sum(), "tool alone would touch", tool[miss].sum())
rng = np.random.default_rng(0)
for i in miss:
    cand = arm5.sample_poses(rng, 20000)
    r = check_interception(arm5, cand, np.repeat(held[i:i+1], len(cand), 0))
    print(i, held[i].round(2), "random held poses intercepting:", r.intercepted.sum(), "of", len(cand))
