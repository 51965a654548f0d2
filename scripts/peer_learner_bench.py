#!/usr/bin/env python3
"""Peer benchmark: cliplab's fused learner's minibatch step in PyTorch and JAX.

Measures, on this CPU and on one thread, the same PPO minibatch learner step
that cliplab's fused Rust learner (host/src/train/fused/) runs, so the two can
be printed side by side:

  network   separate actor and critic MLP torsos 13 -> 64 -> 64 (tanh), actor
            head 64 -> 3 (logits), critic head 64 -> 1; orthogonal init
            (gain sqrt 2, actor head 0.01, critic head 1), zero biases.
            Initial parameters come from torch.nn.init.orthogonal_ (seeded)
            and are copied into JAX, so every variant starts from the same net.
  step      n = 32 observations [32, 13] (float32, random):
            logits, v = net(obs); logp = log_softmax(logits)[action];
            ratio = exp(logp - old_logp);
            advantages normalised per minibatch with the POPULATION std
            (ddof 0) + 1e-8, as cliplab's normalize_in_place does (CleanRL
            uses torch's unbiased std; with n = 32 the two differ by 1.6%);
            pg = -mean(min(r A, clip(r, 0.8, 1.2) A));
            v_loss = mean(max((v - t)^2, (old_v + clip(v - old_v, -0.2, 0.2) - t)^2))
            (no 0.5 factor); entropy = mean(H);
            loss = pg + 0.1 v_loss - 0.1 entropy; backward;
            global gradient-norm clip at 0.5; Adam lr 1e-3, eps 1e-5.
  data      59 distinct minibatches (one epoch) made up front and cycled; the
            minibatch gather (b_obs[mb_inds]) is NOT timed in any variant.

Variants (microseconds per minibatch step, median of --repeats repeats, each
repeat timing --steps steps after warm-up):
  torch-eager              PyTorch eager, CleanRL style: one step per Python
                           loop iteration (zero_grad, forward, loss, backward,
                           clip_grad_norm_, torch.optim.Adam.step), the loss
                           written with log_softmax + gather as above.
  torch-eager-categorical  the same, but logp and entropy via
                           torch.distributions.Categorical, literally as
                           CleanRL's get_action_and_value does.
  jax-jit                  one jax.jit'ed step (params and Adam state donated)
                           called per minibatch from a Python loop.
  jax-jit-scan             an epoch of 59 minibatch steps inside one jitted
                           lax.scan (PureJaxRL style); reported per step.
  jax-vmap-scan-S          jit(vmap(scan)) over S independent seeds (S = 5, 8;
                           separate params, Adam state and data per seed);
                           reported per seed and step.
  JAX's optimiser is optax: chain(clip_by_global_norm(0.5), adam(1e-3,
  eps=1e-5)) - the same update as torch's clip_grad_norm_ + Adam (torch adds
  1e-6 to the norm before dividing; optax does not).

Threads: before torch or jax is imported the script sets (unless already set)
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 JAX_PLATFORMS=cpu
  XLA_FLAGS="--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
(appended to any XLA_FLAGS already set). Note XLA only acts on the
"--xla_cpu_multi_thread_eigen=false" part; the bare
"intra_op_parallelism_threads=1" token is TensorFlow's name and XLA ignores it
(with a leading "--" XLA aborts with "Unknown flag"). torch gets
torch.set_num_threads(1) and torch.set_num_interop_threads(1). Each table row
shows cpu/wall, the process CPU time over wall time during the timed repeats:
at most about 1.0 means the variant ran on one core (below 1.0 it shared its
core with other load, and cpu-us/step, the median process CPU time per step,
is the less contended figure; us/step and the JSON values are wall time). --pin CPU additionally
pins the process to that one core with sched_setaffinity.

FLOPs per step assumed: forward 2 * sum(d_in * d_out) * n per tower,
backward 2x forward, Adam and elementwise work ignored:
  actor 13*64 + 64*64 + 64*3 = 5120, critic 13*64 + 64*64 + 64*1 = 4992,
  forward 2 * 10112 * 32 = 647,168, total 3x = 1,941,504 FLOP (~1.94 MFLOP).

Usage (venv from scripts/peer-venv.sh):
  PY=$(scripts/peer-venv.sh)
  $PY scripts/peer_learner_bench.py --check          # torch vs JAX, PASS/FAIL
  $PY scripts/peer_learner_bench.py --repeats 3 --json target/peer-bench.json
  $PY scripts/peer_learner_bench.py --only jax --steps 20000
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
_XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " " + _XLA_ONE_THREAD).strip()

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

OBS, HID, ACT = 13, 64, 3
N = 32  # minibatch size
MB_PER_EPOCH = 59
CLIP, VCLIP, VF_COEF, ENT_COEF = 0.2, 0.2, 0.1, 0.1
MAX_GRAD_NORM, LR, ADAM_EPS = 0.5, 1e-3, 1e-5
ADV_EPS = 1e-8
SEEDS_VMAP = (5, 8)
TARGET_REPEAT_S = 1.0

LAYERS = {
    "actor": [(OBS, HID), (HID, HID), (HID, ACT)],
    "critic": [(OBS, HID), (HID, HID), (HID, 1)],
}
FWD_FLOP = 2 * N * sum(i * o for tower in LAYERS.values() for i, o in tower)
STEP_FLOP = 3 * FWD_FLOP  # forward + backward (~2x forward)


# ----------------------------------------------------------------- data & init
def make_data(seed, m=MB_PER_EPOCH):
    """m minibatches of N samples, as float32/int32 numpy arrays [m, N, ...]."""
    rng = np.random.default_rng(1000 + seed)
    return {
        "obs": rng.standard_normal((m, N, OBS), dtype=np.float32),
        "act": rng.integers(0, ACT, (m, N)).astype(np.int32),
        # the initial policy is near uniform (head gain 0.01); jitter old_logp so
        # ratios land on both sides of the clip range
        "old_logp": (np.log(1.0 / ACT) + 0.15 * rng.standard_normal((m, N))).astype(np.float32),
        "adv": rng.standard_normal((m, N)).astype(np.float32),
        "ret": rng.standard_normal((m, N)).astype(np.float32),
        "old_v": (0.3 * rng.standard_normal((m, N))).astype(np.float32),
    }


def torch_net(seed):
    import torch
    from torch import nn

    torch.manual_seed(seed)

    def layer(i, o, gain):
        lin = nn.Linear(i, o)
        nn.init.orthogonal_(lin.weight, gain)
        nn.init.zeros_(lin.bias)
        return lin

    class Agent(nn.Module):
        def __init__(self):
            super().__init__()
            g = math.sqrt(2.0)
            self.actor = nn.Sequential(layer(OBS, HID, g), nn.Tanh(), layer(HID, HID, g), nn.Tanh(),
                                       layer(HID, ACT, 0.01))
            self.critic = nn.Sequential(layer(OBS, HID, g), nn.Tanh(), layer(HID, HID, g), nn.Tanh(),
                                        layer(HID, 1, 1.0))

    return Agent()


def torch_params_np(agent):
    """{"actor": [(W [in, out], b), ...], "critic": [...]} as numpy float32."""
    out = {}
    for name in ("actor", "critic"):
        seq = getattr(agent, name)
        out[name] = [(seq[k].weight.detach().numpy().T.copy(), seq[k].bias.detach().numpy().copy())
                     for k in (0, 2, 4)]
    return out


# ----------------------------------------------------------------------- torch
def torch_setup(seed, categorical=False):
    import torch

    agent = torch_net(seed)
    opt = torch.optim.Adam(agent.parameters(), lr=LR, eps=ADAM_EPS)
    data = make_data(seed)
    mbs = [{k: torch.from_numpy(v[i]).long() if k == "act" else torch.from_numpy(v[i])
            for k, v in data.items()} for i in range(MB_PER_EPOCH)]
    Categorical = torch.distributions.Categorical

    def step(mb):
        logits = agent.actor(mb["obs"])
        v = agent.critic(mb["obs"]).view(-1)
        if categorical:
            dist = Categorical(logits=logits)
            logp = dist.log_prob(mb["act"])
            entropy = dist.entropy().mean()
        else:
            lsm = torch.log_softmax(logits, dim=-1)
            logp = lsm.gather(1, mb["act"].unsqueeze(1)).squeeze(1)
            entropy = -(lsm.exp() * lsm).sum(-1).mean()
        ratio = (logp - mb["old_logp"]).exp()
        adv = mb["adv"]
        adv = (adv - adv.mean()) / (adv.std(correction=0) + ADV_EPS)
        pg = -torch.min(ratio * adv, torch.clamp(ratio, 1 - CLIP, 1 + CLIP) * adv).mean()
        t, old_v = mb["ret"], mb["old_v"]
        v_clipped = old_v + torch.clamp(v - old_v, -VCLIP, VCLIP)
        v_loss = torch.max((v - t) ** 2, (v_clipped - t) ** 2).mean()
        loss = pg + VF_COEF * v_loss - ENT_COEF * entropy
        opt.zero_grad()
        loss.backward()
        norm = torch.nn.utils.clip_grad_norm_(agent.parameters(), MAX_GRAD_NORM)
        opt.step()
        step.last_grad_norm = norm
        return loss.detach()

    return agent, mbs, step


def torch_runner(categorical):
    _, mbs, step = torch_setup(0, categorical)
    state = {"i": 0}

    def run(calls):
        i = state["i"]
        for _ in range(calls):
            step(mbs[i])
            i = (i + 1) % MB_PER_EPOCH
        state["i"] = i

    return run


# ------------------------------------------------------------------------- jax
def jax_parts():
    import jax
    import jax.numpy as jnp
    import optax

    tx = optax.chain(optax.clip_by_global_norm(MAX_GRAD_NORM), optax.adam(LR, eps=ADAM_EPS))

    def mlp(layers, x):
        for k, (w, b) in enumerate(layers):
            x = x @ w + b
            if k < len(layers) - 1:
                x = jnp.tanh(x)
        return x

    def loss_fn(p, mb):
        logits = mlp(p["actor"], mb["obs"])
        v = mlp(p["critic"], mb["obs"])[:, 0]
        lsm = jax.nn.log_softmax(logits, axis=-1)
        logp = jnp.take_along_axis(lsm, mb["act"][:, None], axis=1)[:, 0]
        entropy = jnp.mean(-jnp.sum(jnp.exp(lsm) * lsm, axis=-1))
        ratio = jnp.exp(logp - mb["old_logp"])
        adv = mb["adv"]
        adv = (adv - adv.mean()) / (adv.std() + ADV_EPS)  # ddof=0
        pg = -jnp.mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1 - CLIP, 1 + CLIP) * adv))
        t, old_v = mb["ret"], mb["old_v"]
        v_clipped = old_v + jnp.clip(v - old_v, -VCLIP, VCLIP)
        v_loss = jnp.mean(jnp.maximum((v - t) ** 2, (v_clipped - t) ** 2))
        return pg + VF_COEF * v_loss - ENT_COEF * entropy

    def step(p, s, mb):
        loss, g = jax.value_and_grad(loss_fn)(p, mb)
        upd, s = tx.update(g, s, p)
        return optax.apply_updates(p, upd), s, loss

    def epoch(p, s, data):
        def body(carry, mb):
            p, s = carry
            p, s, loss = step(p, s, mb)
            return (p, s), loss

        (p, s), losses = jax.lax.scan(body, (p, s), data)
        return p, s, losses

    return jax, jnp, tx, step, epoch


def jax_params(seed):
    import jax.numpy as jnp

    pn = torch_params_np(torch_net(seed))
    return {k: [(jnp.asarray(w), jnp.asarray(b)) for w, b in v] for k, v in pn.items()}


def jax_runner(kind, seeds=1):
    jax, jnp, tx, step, epoch = jax_parts()
    if kind == "jit":
        p = jax_params(0)
        s = tx.init(p)
        data = make_data(0)
        mbs = [{k: jnp.asarray(v[i]) for k, v in data.items()} for i in range(MB_PER_EPOCH)]
        f = jax.jit(step, donate_argnums=(0, 1))
        state = {"p": p, "s": s, "i": 0}

        def run(calls):
            p, s, i = state["p"], state["s"], state["i"]
            for _ in range(calls):
                p, s, _loss = f(p, s, mbs[i])
                i = (i + 1) % MB_PER_EPOCH
            jax.block_until_ready(p)
            state.update(p=p, s=s, i=i)

        return run

    if kind == "scan":
        p = jax_params(0)
        s = tx.init(p)
        data = {k: jnp.asarray(v) for k, v in make_data(0).items()}
        f = jax.jit(epoch, donate_argnums=(0, 1))
    else:  # vmap over seeds
        ps = [jax_params(i) for i in range(seeds)]
        p = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *ps)
        s = jax.vmap(tx.init)(p)
        ds = [make_data(i) for i in range(seeds)]
        data = {k: jnp.asarray(np.stack([d[k] for d in ds])) for k in ds[0]}
        f = jax.jit(jax.vmap(epoch), donate_argnums=(0, 1))
    state = {"p": p, "s": s}

    def run(calls):
        p, s = state["p"], state["s"]
        for _ in range(calls):
            p, s, _losses = f(p, s, data)
        jax.block_until_ready(p)
        state.update(p=p, s=s)

    return run


# --------------------------------------------------------------------- timing
def measure(run, steps_per_call, steps, repeats):
    """Median wall us per step, per-repeat wall us, steps per repeat, process
    CPU time / wall time over the repeats, median CPU us per step."""
    run(1)  # compile / first-call costs
    calls = 1
    while True:  # calibrate: grow until a batch of calls takes >= 0.1 s
        t0 = time.perf_counter()
        run(calls)
        dt = time.perf_counter() - t0
        if dt >= 0.1 or calls >= 1 << 20:
            break
        calls *= 2
    per_call = dt / calls
    if steps is None:
        calls = max(1, math.ceil(TARGET_REPEAT_S / per_call))
    else:
        calls = max(1, math.ceil(steps / steps_per_call))
    run(max(1, calls // 5))  # warm-up
    times, cpu_times = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        run(calls)
        times.append(time.perf_counter() - t0)
        cpu_times.append(time.process_time() - c0)
    steps_done = calls * steps_per_call
    us = [t / steps_done * 1e6 for t in times]
    cpu_us = statistics.median(c / steps_done * 1e6 for c in cpu_times)
    return statistics.median(us), us, steps_done, sum(cpu_times) / sum(times), cpu_us


# ---------------------------------------------------------------------- check
def check():
    """One step (and one 3-step scan / vmap) in torch and JAX from identical
    parameters and data; loss and updated parameters must agree to 1e-4."""
    import torch

    torch.set_num_threads(1)
    jax, jnp, tx, step, epoch = jax_parts()
    tol = 1e-4
    ok = True

    def compare(what, agent, p, t_losses, j_losses):
        nonlocal ok
        tp = torch_params_np(agent)
        pairs = [(t, j) for k in tp for tl_, jl_ in zip(tp[k], p[k]) for t, j in zip(tl_, jl_)]
        dp = max(float(np.max(np.abs(np.asarray(j) - t))) for t, j in pairs)
        dl = float(np.max(np.abs(np.asarray(t_losses) - np.asarray(j_losses))))
        good = dp <= tol and dl <= tol
        ok &= good
        print(f"  {what:34s} max|dloss| {dl:.2e}  max|dparam| {dp:.2e}  {'ok' if good else 'MISMATCH'}")

    # 1: one step, torch-eager vs jax-jit
    agent, mbs, tstep = torch_setup(0)
    tl = [float(tstep(mbs[0]))]
    p0 = jax_params(0)
    data = make_data(0)
    mb0 = {k: jnp.asarray(v[0]) for k, v in data.items()}
    p, s, jl = jax.jit(step)(p0, tx.init(p0), mb0)
    compare("1 step: torch-eager vs jax-jit", agent, p, tl, [float(jl)])

    # 2: three steps, torch-eager vs jax-jit-scan
    agent, mbs, tstep = torch_setup(0)
    tl = [float(tstep(mbs[i])) for i in range(3)]
    print(f"  (torch grad norm before clipping, step 3: {float(tstep.last_grad_norm):.3f}; clip at {MAX_GRAD_NORM})")
    p0 = jax_params(0)
    p, s, jl = jax.jit(epoch)(p0, tx.init(p0), {k: jnp.asarray(v[:3]) for k, v in data.items()})
    compare("3 steps: torch-eager vs jax-jit-scan", agent, p, tl, jl)

    # 3: three steps, seed 1 of a 2-seed vmap vs torch seed 1
    agent, mbs, tstep = torch_setup(1)
    tl = [float(tstep(mbs[i])) for i in range(3)]
    ps = [jax_params(i) for i in range(2)]
    pv = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *ps)
    ds = [make_data(i) for i in range(2)]
    dv = {k: jnp.asarray(np.stack([d[k][:3] for d in ds])) for k in ds[0]}
    p, s, jl = jax.jit(jax.vmap(epoch))(pv, jax.vmap(tx.init)(pv), dv)
    p1 = jax.tree_util.tree_map(lambda x: x[1], p)
    compare("3 steps: torch seed 1 vs vmap seed 1", agent, p1, tl, jl[1])

    print("PASS" if ok else "FAIL")
    return ok


# ----------------------------------------------------------------------- main
def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def versions(only):
    v = {"python": platform.python_version(), "numpy": np.__version__}
    if only in (None, "torch"):
        import torch

        v["torch"] = torch.__version__
    if only in (None, "jax"):
        import jax
        import jaxlib
        import optax

        v.update(jax=jax.__version__, jaxlib=jaxlib.__version__, optax=optax.__version__)
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats per variant (median reported)")
    ap.add_argument("--steps", type=int, default=None,
                    help="timed minibatch steps per repeat (default: sized so a repeat is ~1 s); "
                         "scan variants round up to whole epochs of 59 (x S seeds)")
    ap.add_argument("--only", choices=("torch", "jax"), default=None)
    ap.add_argument("--json", metavar="PATH", default=None, help="also write results as JSON")
    ap.add_argument("--check", action="store_true",
                    help="only check torch and JAX agree on identical init and data; exit 0 on PASS")
    ap.add_argument("--pin", type=int, metavar="CPU", default=None,
                    help="pin the process to this one CPU (sched_setaffinity)")
    args = ap.parse_args()

    if args.pin is not None:
        os.sched_setaffinity(0, {args.pin})
    if args.check:
        sys.exit(0 if check() else 1)

    variants = []
    if args.only in (None, "torch"):
        import torch

        torch.set_num_threads(1)
        torch.set_num_interop_threads(1)
        variants += [("torch-eager", lambda: torch_runner(False), 1),
                     ("torch-eager-categorical", lambda: torch_runner(True), 1)]
    if args.only in (None, "jax"):
        variants += [("jax-jit", lambda: jax_runner("jit"), 1),
                     ("jax-jit-scan", lambda: jax_runner("scan"), MB_PER_EPOCH)]
        variants += [(f"jax-vmap-scan-{s}", (lambda s=s: jax_runner("vmap", s)), MB_PER_EPOCH * s)
                     for s in SEEDS_VMAP]

    started = datetime.datetime.now(datetime.timezone.utc)
    meta = {
        "date": started.isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "nproc": os.cpu_count(),
        "affinity": sorted(os.sched_getaffinity(0)),
        "loadavg_at_start": os.getloadavg(),
        "versions": versions(args.only),
        "XLA_FLAGS": os.environ["XLA_FLAGS"],
        "minibatch": N, "minibatches_per_epoch": MB_PER_EPOCH, "vmap_seeds": list(SEEDS_VMAP),
        "flop_per_step": STEP_FLOP, "flop_forward": FWD_FLOP,
        "adv_norm": "population std (ddof 0) + 1e-8",
        "jax_optimizer": "optax chain(clip_by_global_norm(0.5), adam(1e-3, eps=1e-5))",
        "repeats": args.repeats,
        "details": {},
    }
    print(f"# {meta['date']}  cpu: {meta['cpu']}  nproc: {meta['nproc']}  "
          f"loadavg: {' '.join(f'{x:.2f}' for x in meta['loadavg_at_start'])}")
    print("# " + "  ".join(f"{k} {v}" for k, v in meta["versions"].items()))
    print(f"# minibatch {N}, FLOP/step assumed {STEP_FLOP:,} (forward {FWD_FLOP:,} x3), "
          f"median of {args.repeats} repeats")
    print(f"{'variant':26s} {'us/step':>10s} {'min':>9s} {'max':>9s} {'GFLOP/s':>8s} "
          f"{'steps/rep':>10s} {'cpu/wall':>8s} {'cpu-us/step':>10s}")
    results = {}
    for name, make, per_call in variants:
        med, us, steps, cpu_ratio, cpu_us = measure(make(), per_call, args.steps, args.repeats)
        gflops = STEP_FLOP / (med * 1e3)
        results[name] = med
        meta["details"][name] = {"us_per_step": med, "us_per_repeat": us, "gflops": gflops,
                                 "steps_per_repeat": steps, "cpu_over_wall": cpu_ratio,
                                 "cpu_us_per_step": cpu_us}
        print(f"{name:26s} {med:10.2f} {min(us):9.2f} {max(us):9.2f} {gflops:8.3f} "
              f"{steps:10d} {cpu_ratio:8.2f} {cpu_us:10.2f}", flush=True)

    if args.json:
        out = dict(results)
        out["meta"] = meta
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
        print(f"# wrote {args.json}")


if __name__ == "__main__":
    main()
