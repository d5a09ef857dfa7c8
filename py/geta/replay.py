"""Recorded episodes: ``RecordEpisode`` writes them, ``geta.replay(path)`` plays them back.

An episode file is an ``.npz`` archive (``numpy.load``) with, for ``T`` recorded states (the reset
state and one per step):

=================  ===============  =======================================================================
key                shape, dtype     meaning
=================  ===============  =======================================================================
``format``         ``()``, str      ``"geta-episode-1"``
``env_id``         ``()``, str      the env, e.g. ``"geta/SagittalCylinder-v0"``
``dt``             ``()``, float64  control period (s)
``camera_distance``  ``()``, float  distance of the env's tracking camera (m)
``time``           ``(T,)``         simulated time of each state (s)
``target``         ``(T, 3)``       the point the camera tracks (world frame, z up)
``primitives``     ``(T, N, 15)``   per state the scene's primitives, one row each, padded to the largest
                                    count ``N`` with rows whose kind is ``-1``
``info/<key>``     ``(T,)``         each info term (reward terms, ``cop``, ``cylinder_speed``, ...)
``reward``         ``(T,)``         the reward of the step that led to the state (0 for the reset state)
=================  ===============  =======================================================================

A primitive row is ``[kind, x, y, z, qw, qx, qy, qz, s0, s1, s2, r, g, b, alpha]``: a pose in the world
frame (position, unit quaternion) and sizes along the pose's axes, with ``kind`` 0 sphere (s0 radius),
1 capsule (s0 radius, s1 half segment length along local y), 2 box (half extents), 3 cylinder (s0 radius,
s1 half length along local y, s2 stripes), 4 arrow (tail at the position, s0 shaft radius, s1 length
along local y); colors linear in [0, 1].
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium
import numpy as np

from geta import _native

FORMAT = "geta-episode-1"


class RecordEpisode(gymnasium.Wrapper):
    """Records every state of each episode of a geta env; ``save(path)`` writes the last one.

    With ``path`` given, each finished episode is also written there (``{episode}`` in the path is
    replaced by the episode's number).
    """

    def __init__(self, env: gymnasium.Env, path: str | os.PathLike | None = None):
        super().__init__(env)
        native = getattr(env.unwrapped, "_env", None)
        if not hasattr(native, "scene"):
            raise TypeError(f"RecordEpisode needs a geta env, got {type(env.unwrapped).__name__}")
        self._native = native
        self.path = None if path is None else os.fspath(path)
        self.episode = -1
        self._frames: list[np.ndarray] = []
        self._targets: list[np.ndarray] = []
        self._infos: list[dict[str, float]] = []
        self._rewards: list[float] = []
        self._last: dict[str, np.ndarray] | None = None

    def _capture(self, info: dict[str, Any], reward: float) -> None:
        rows, target = self._native.scene()
        self._frames.append(rows)
        self._targets.append(target)
        self._infos.append({k: float(v) for k, v in info.items()})
        self._rewards.append(float(reward))

    def reset(self, **kwargs):
        self._finish()
        obs, info = self.env.reset(**kwargs)
        self.episode += 1
        self._capture(info, 0.0)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._capture(info, reward)
        if terminated or truncated:
            self._finish()
        return obs, reward, terminated, truncated, info

    def close(self):
        self._finish()
        super().close()

    def _finish(self) -> None:
        if not self._frames:
            return
        self._last = self._arrays()
        self._frames, self._targets, self._infos, self._rewards = [], [], [], []
        if self.path is not None:
            self.save(self.path.replace("{episode}", str(self.episode)))

    def _arrays(self) -> dict[str, np.ndarray]:
        n = max(len(f) for f in self._frames)
        prims = np.zeros((len(self._frames), n, _native.EXPORT_ROW))
        prims[:, :, 0] = -1.0
        for k, f in enumerate(self._frames):
            prims[k, : len(f)] = f
        u = self.env.unwrapped
        keys = list(self._infos[0])
        out = {
            "format": np.array(FORMAT),
            "env_id": np.array(u.env_id),
            "dt": np.array(u.dt),
            "camera_distance": np.array(u._env.camera_distance),
            "time": np.array([i.get("time", k * u.dt) for k, i in enumerate(self._infos)]),
            "target": np.array(self._targets),
            "primitives": prims,
            "reward": np.array(self._rewards),
        }
        for key in keys:
            out[f"info/{key}"] = np.array([i.get(key, np.nan) for i in self._infos])
        return out

    def save(self, path: str | os.PathLike) -> str:
        """Writes the current (or, between episodes, the last) episode to ``path``; returns the path."""
        arrays = self._arrays() if self._frames else self._last
        if arrays is None:
            raise ValueError("nothing recorded yet: reset and step the env first")
        path = os.fspath(path)
        np.savez_compressed(path, **arrays)
        return path if path.endswith(".npz") else path + ".npz"


def load(path: str | os.PathLike) -> dict[str, Any]:
    """Reads an episode file, checking its format; info terms come back under ``"info"``."""
    with np.load(path, allow_pickle=False) as z:
        if "format" not in z or str(z["format"]) != FORMAT:
            raise ValueError(f"{os.fspath(path)!r} is not a geta episode file (format {FORMAT!r})")
        ep: dict[str, Any] = {k: z[k] for k in z.files if not k.startswith("info/")}
        ep["info"] = {k[len("info/") :]: z[k] for k in z.files if k.startswith("info/")}
    prims = ep["primitives"]
    t = len(ep["time"])
    if prims.ndim != 3 or prims.shape[0] != t or prims.shape[2] != 15 or ep["target"].shape != (t, 3):
        raise ValueError(
            f"inconsistent episode file: primitives {prims.shape}, target {ep['target'].shape}, {t} times"
        )
    ep["env_id"], ep["format"] = str(ep["env_id"]), str(ep["format"])
    return ep


def frames(
    path_or_episode, width: int = 480, height: int = 480, camera: str = "side", every: int = 1
) -> np.ndarray:
    """The recorded states as ``(T', height, width, 3)`` uint8 frames, drawn by the CPU renderer."""
    ep = load(path_or_episode) if not isinstance(path_or_episode, dict) else path_or_episode
    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every must be an int >= 1, got {every!r}")
    dist = float(ep.get("camera_distance", 4.5))
    return np.stack(
        [
            _native.render_rows(rows, tuple(target), width, height, camera, dist)
            for rows, target in zip(ep["primitives"][::every], ep["target"][::every], strict=True)
        ]
    )


def replay(
    path: str | os.PathLike,
    mode: str = "viewer",
    out: str | os.PathLike | None = None,
    *,
    width: int = 480,
    height: int = 480,
    camera: str = "side",
    fps: float | None = None,
    port: int = 8080,
    realtime: bool = True,
    loop: bool = False,
    viewer=None,
):
    """Plays a recorded episode file.

    ``mode="viewer"`` plays it in the browser viewer (``viewer.url``; pass ``viewer`` to reuse one) and
    returns the viewer. ``mode="video"`` renders it to ``out`` (an ``.mp4``; needs the ``[video]``
    extra, or ``.gif``) at ``fps`` frames per second (default: real time, at most 50 fps, states
    skipped to match) and returns the path.
    """
    ep = load(path)
    if mode == "viewer":
        from geta.viewer import Viewer, play

        v = viewer if viewer is not None else Viewer(port=port, title=ep["env_id"])
        play(v, ep["primitives"], ep["info"], ep["time"], ep["target"], realtime=realtime, loop=loop)
        return v
    if mode != "video":
        raise ValueError(f"mode must be 'viewer' or 'video', got {mode!r}")
    if out is None:
        raise ValueError("mode='video' needs out, the video file to write")
    dt = float(ep["dt"])
    fps = min(50.0, 1.0 / dt) if fps is None else float(fps)
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    every = max(1, int(round(1.0 / (fps * dt))))
    video = frames(ep, width, height, camera, every)
    out = os.fspath(out)
    import imageio.v3 as iio

    if out.endswith(".gif"):
        iio.imwrite(out, video, duration=1000.0 / fps, loop=0)
    else:
        iio.imwrite(out, video, fps=fps, codec="libx264", macro_block_size=1)
    return out
