import supersuit as ss

from cliplab_pistonball import parallel_env

# The paper's preprocessing, as PettingZoo's CleanRL tutorial wraps pistonball_v6.
env = parallel_env(n_pistons=15, continuous=False, random_drop=False)
env = ss.color_reduction_v0(env)  # grayscale
env = ss.resize_v1(env, 64, 64)
env = ss.frame_stack_v1(env, 4)
observations, infos = env.reset(seed=0)
print(observations["piston_0"].shape)  # (64, 64, 4)
# parallel_env(obs_mode="pixels64") computes the same stacks in Rust (as 4 x 64 x 64).
