"""gymnasium registration of every geta env id."""

import gymnasium

# id -> (entry point, max_episode_steps)
ENVS: dict[str, tuple[str, int]] = {
    "geta/SagittalCylinder-v0": ("geta.envs:SagittalCylinderEnv", 5000),
    "geta/FrontalBalance-v0": ("geta.envs:FrontalBalanceEnv", 5000),
}


def register_envs() -> None:
    for env_id, (entry_point, max_steps) in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)
