import sys, numpy as np, torch
torch.set_num_threads(1)
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_sb3 import CoachGANStudent
from coachgan_sb3.coachgan.tennis.evaluation import interception_score
import benchmarks.coachgan_transfer as st
run = sys.argv[1]
held = LaunchRanges().sample(np.random.default_rng(st.HELD_OUT_SEED), 500)
arm5 = ArmSpec.default(5)
for name in ("actual_kinematics", "approximated_kinematics", "rebound_speed"):
    m = CoachGANStudent.load(f"{run}/student_{name}.zip", env=st.student_env())
    sto = [interception_score(arm5, m.sample_poses(held, seed=s), held) for s in range(5)]
    det = interception_score(arm5, m.sample_poses(held, deterministic=True), held)
    print(name, "stochastic seeds 0-4", sto, "deterministic", det)
