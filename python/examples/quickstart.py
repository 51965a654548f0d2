from cliplab_pistonball import parallel_env

env = parallel_env(n_pistons=20, continuous=False)  # pistonball_v6's arguments and defaults
observations, infos = env.reset(seed=42)  # {"piston_0": (457, 120, 3) uint8, ...}
while env.agents:  # one episode, uniformly random actions
    actions = {agent: env.action_space(agent).sample() for agent in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
success = terminations["piston_0"]
print(f"{env.unwrapped.frames} cycles, success {success}, last reward {rewards['piston_0']:.2f}")
env.close()
