"""Gymnasium environments of the ftc drawer task, registered on import.

    import gymnasium as gym
    import ftc_gym  # registers ftc/PandaDrawer-v0

    env = gym.make("ftc/PandaDrawer-v0", faults="all")                 # one environment
    envs = gym.make_vec("ftc/PandaDrawer-v0", num_envs=64, faults="all")  # the batched one

Without the import, gymnasium's "module:id" form also works:
``gym.make("ftc_gym:ftc/PandaDrawer-v0")``. The episode rule, the info layout
and the privileged critic state are described in `ftc_gym.envs`.
"""

from gymnasium.envs.registration import register, registry

from ftc_gym.envs import ENV_ID, PandaDrawerEnv, PandaDrawerVectorEnv

__all__ = ["ENV_ID", "PandaDrawerEnv", "PandaDrawerVectorEnv"]

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="ftc_gym.envs:PandaDrawerEnv",
        vector_entry_point="ftc_gym.envs:PandaDrawerVectorEnv",
        # The task ends its own episodes at its time limit (truncated), so no TimeLimit wrapper.
        max_episode_steps=None,
    )
