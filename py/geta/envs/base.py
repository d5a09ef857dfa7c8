"""The gymnasium face shared by every geta env: a thin wrapper over ``geta._native.Env``."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from geta import _native


class GetaEnv(gymnasium.Env, EzPickle):
    """A gymnasium env whose physics, reward and termination run in Rust.

    Subclasses set ``env_id`` and document the env. kwargs are passed to the Rust configuration by
    name; an unknown kwarg raises ``ValueError`` listing the known ones.
    """

    env_id: str
    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"]}

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str | None = None,
        viewer_port: int = 8080,
        **kwargs: Any,
    ):
        EzPickle.__init__(
            self,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
            viewer_port=viewer_port,
            **kwargs,
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes'] + [None]}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self._env = _native.Env(self.env_id, **kwargs)
        self.geta_kwargs = dict(kwargs)
        self._seeded = False
        self.observation_space = spaces.Box(self._env.obs_low, self._env.obs_high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._env.action_dim,), dtype=np.float32)
        self.dt = self._env.dt
        # One frame per control step, so RecordVideo writes real-time videos.
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.viewer = None
        if render_mode == "human":
            from geta.viewer import Viewer

            # The browser viewer (``self.viewer.url``); steps are paced to real time.
            self.viewer = Viewer(port=viewer_port, title=self.env_id)
        elif render_mode is not None:
            self.render()  # fail now, not in the middle of an episode, on a bad width/height/camera

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            # An env never seeded draws its seed from gymnasium's np_random (itself seeded from entropy);
            # later unseeded resets continue the Rust env's random stream.
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        obs = self._env.reset(seed)
        info = self._env.info()
        if self.viewer is not None:
            self.viewer.reset_history()
            self.viewer.show(*self._scene_and(info))
        return obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        obs, reward, terminated, truncated = self._env.step(np.ascontiguousarray(action))
        info = self._env.info()
        if self.viewer is not None:
            self.viewer.show(*self._scene_and(info))
            self.viewer.tick(self.dt)
        return obs, reward, terminated, truncated, info

    def __getstate__(self) -> dict[str, Any]:
        # EzPickle recreates the env from its constructor arguments; the spec gym.make attached is kept.
        return {**EzPickle.__getstate__(self), "spec": self.spec}

    def __setstate__(self, state: dict[str, Any]) -> None:
        EzPickle.__setstate__(self, state)
        self.spec = state.get("spec")

    def render(self):
        """An ``(height, width, 3)`` uint8 frame (``render_mode="rgb_array"``), drawn on the CPU in Rust.

        ``camera`` is ``"side"``, ``"front"`` or ``"three_quarter"``; it tracks the robot. With
        ``render_mode="human"`` the browser viewer at ``self.viewer.url`` (``viewer_port``) shows the
        rollout live; ``step`` and ``reset`` update it and pace the rollout to real time.
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.render_mode == "human":
            self.viewer.show(*self._scene_and(self._env.info()))
            return None
        return self._env.render(self.width, self.height, self.camera)

    def _scene_and(self, info):
        rows, target = self._env.scene()
        return rows, info, None, target

    def close(self):
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None
        super().close()
