import warnings; warnings.filterwarnings("ignore")
import numpy as np, hashlib, sys
import os, importlib; mw = importlib.import_module("pettingzoo.sisl." + os.environ.get("MW", "multiwalker_v9"))

def episode(env, seed, policy, rng):
    obs,_ = env.reset(seed=seed); b = env.unwrapped.env
    ret = {a:0.0 for a in env.agents}; rs = []; T=0; last=None
    h = hashlib.sha256()
    while env.agents:
        acts = {a: policy(obs[a], rng) for a in env.agents}
        obs, r, te, tr, _ = env.step(acts); T += 1
        for a in r: ret[a] += r[a]; rs.append(r[a])
        for a in sorted(obs): h.update(obs[a].tobytes())
        last = (te, tr)
    cause = ("package_fell" if b.game_over else "walker_fell" if b.fallen_walkers.any() else
             "package_x<0" if b.package.position.x < 0 else
             "success" if b.package.position.x > (b.terrain_length-10)*14/30 else "max_cycles")
    return T, ret, rs, cause, b.package.position.x, last, h.hexdigest()[:16], b.fallen_walkers.copy()

rand = lambda o, rng: rng.uniform(-1,1,4).astype(np.float32)
zero = lambda o, rng: np.zeros(4, np.float32)
const = lambda o, rng: np.array([0.5,-0.5,0.5,-0.5], np.float32)
mode = sys.argv[1]
env = mw.parallel_env()
if mode == "hash":
    T, ret, rs, cause, px, last, hh, fw = episode(env, 3, rand, np.random.default_rng(123)); print("hash", T, hh); sys.exit()
pol = {"rand": rand, "zero": zero, "const": const}[mode]
rng = np.random.default_rng(2026)
Ts=[]; R=[]; allr=[]; causes={}
for ep in range(int(sys.argv[2])):
    T, ret, rs, cause, px, last, hh, fw = episode(env, ep, pol, rng)
    Ts.append(T); R.append(np.mean(list(ret.values()))); allr += rs; causes[cause]=causes.get(cause,0)+1
    if ep < 5: print(f"ep{ep} T={T} return(per agent)={[round(v,2) for v in ret.values()]} cause={cause} pkg_x={px:.3f} fallen={fw.astype(int)} final_term={list(last[0].values())} trunc={list(last[1].values())}")
rs = np.array(allr); nonterm = rs[rs > -50]
print(mode, "episodes", len(Ts), "len mean/min/max", np.mean(Ts), min(Ts), max(Ts), "median", np.median(Ts))
print("return mean/min/max", round(np.mean(R),2), round(min(R),2), round(max(R),2))
print("step reward min/max", rs.min(), rs.max(), "; excluding terminal (-100) steps: min/max/mean/std", nonterm.min(), nonterm.max(), nonterm.mean(), nonterm.std())
print("causes", causes)
