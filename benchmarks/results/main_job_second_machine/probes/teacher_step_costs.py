import time, torch, numpy as np
torch.set_num_threads(1)
from coachgan_sb3 import ConditionalWGANGP
rng=np.random.default_rng(0)
c=rng.normal(size=(1800,5)).astype(np.float32); x=rng.normal(size=(1800,2)).astype(np.float32)
cands={'base':{}, 'batch128':{'batch_size':128}, 'h96':{'hidden':(96,96)}, 'h64':{'hidden':(64,64)}, 'ncrit3':{'n_critic':3}}
res={k:[] for k in cands}
for rep in range(3):
    for k,kw in cands.items():
        t=ConditionalWGANGP(5,2,**kw); t.fit(c,x,5)
        s=time.perf_counter(); t.fit(c,x,60); res[k].append((time.perf_counter()-s)/60*1000)
for k,v in res.items(): print(k, ['%.1f'%a for a in v], 'ratio %.2f'%(min(v)/min(res['base'])))
