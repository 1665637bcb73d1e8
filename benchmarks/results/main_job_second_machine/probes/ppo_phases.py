import time, torch
torch.set_num_threads(1)
from coachgan_sb3.coachgan.tennis.expert import train_expert
import stable_baselines3.common.on_policy_algorithm as opa
from stable_baselines3 import PPO
tt={'collect':0,'train':0}
orig_c=opa.OnPolicyAlgorithm.collect_rollouts
orig_t=PPO.train
def c(self,*a,**k):
    t=time.perf_counter(); r=orig_c(self,*a,**k); tt['collect']+=time.perf_counter()-t; return r
def tr(self,*a,**k):
    t=time.perf_counter(); r=orig_t(self,*a,**k); tt['train']+=time.perf_counter()-t; return r
opa.OnPolicyAlgorithm.collect_rollouts=c; PPO.train=tr
t=time.perf_counter()
m=train_expert(40960, seed=0, n_joints=4, validation_launches=0)
print(tt, time.perf_counter()-t)
