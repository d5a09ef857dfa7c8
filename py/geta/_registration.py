"""gymnasium registration of every geta env id."""

from __future__ import annotations

import functools
import importlib

import gymnasium

# id -> (entry point of the single env, max_episode_steps)
ENVS: dict[str, tuple[str, int]] = {
    "geta/SagittalCylinder-v0": ("geta.envs:SagittalCylinderEnv", 5000),
    "geta/FrontalBalance-v0": ("geta.envs:FrontalBalanceEnv", 5000),
    "geta/CylinderBalance-v0": ("geta.envs:CylinderBalanceEnv", 10000),  # 20 s at 2 ms
    "geta/CylinderWalk-v0": ("geta.envs:CylinderWalkEnv", 20000),  # 40 s at 2 ms
    "geta/CyclicGait-v0": ("geta.envs:CyclicGaitEnv", 25000),
    # The clip's end truncates first; this only bounds a runaway loop (100 s at 2 ms).
    "geta/MocapTrack-v0": ("geta.envs:MocapTrackEnv", 50000),
}


def env_class(env_id: str) -> type:
    module, name = ENVS[env_id][0].split(":")
    return getattr(importlib.import_module(module), name)


def make_vector(env_id: str, num_envs: int = 1, **kwargs):
    from geta.vector import GetaVectorEnv

    # Env kwargs the Rust config takes in another form (CyclicGait-v0's sim_params dict).
    native_kwargs = getattr(env_class(env_id), "native_kwargs", None)
    return GetaVectorEnv(env_id, num_envs, **(native_kwargs(kwargs) if native_kwargs else kwargs))


def _vector_entry_point(env_id: str):
    # A partial of a module-level function, so that specs (and the vector envs holding them) pickle.
    return functools.partial(make_vector, env_id)


def register_envs() -> None:
    for env_id, (entry_point, max_steps) in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=_vector_entry_point(env_id),
                max_episode_steps=max_steps,
            )
