"""Interactive 3D viewer in the browser (``render_mode="human"`` and ``geta.replay``), built on viser.

The env describes what it shows as exported primitive rows (``Env.scene()``, one row of 15 floats per
primitive, see ``geta.replay`` for the layout); the viewer mirrors them as three.js meshes, adds the
ground, markers for the centre of mass and pressure when the info terms carry them
(``com_x, com_y, com_z`` / ``cop_x, cop_y, cop_z``, world frame), and time-series panels of the info
terms (reward terms, cylinder speed, COP, push force). Install with ``pip install geta[viewer]``.
"""

from __future__ import annotations

import time as _time
from collections.abc import Mapping, Sequence

import numpy as np

ROW = 15
SPHERE, CAPSULE, CUBOID, CYLINDER, ARROW = range(5)
# viser's cylinders stand along their local z; geta's along local y: a quarter turn about x maps one
# to the other (w, x, y, z).
_Z_TO_Y = np.array([np.cos(-np.pi / 4), np.sin(-np.pi / 4), 0.0, 0.0])
_HISTORY = 2000
_PANELS = {
    "rewards": lambda k: k.startswith("reward_"),
    "cylinder speed (m/s)": lambda k: k == "cylinder_speed",
    "COP / COM": lambda k: k in ("cop", "com", "cop_desired", "cop_x", "com_x"),
    "push force (N)": lambda k: k == "push_force",
}


def _import_viser():
    try:
        import viser
    except ImportError as e:
        raise ImportError(
            "render_mode='human' and geta.replay need the viewer extra: pip install 'geta[viewer]'"
        ) from e
    return viser


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _color(row: np.ndarray) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in np.clip(row[11:14], 0.0, 1.0))


def check_rows(rows) -> np.ndarray:
    """``rows`` as an ``(n, 15)`` float array, or ``ValueError`` naming the problem."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != ROW:
        raise ValueError(f"rows must have shape (n, {ROW}), got {rows.shape}")
    return rows


class Viewer:
    """A viser server showing geta scenes; open ``viewer.url`` in a browser.

    ``show(rows, info)`` updates the 3D scene and appends ``info`` to the panels. ``realtime`` paces
    calls to ``tick(dt)`` so that simulated time runs at wall-clock speed; ``max_fps`` limits how
    often the browser is updated (every call still feeds the panels).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        title: str = "geta",
        max_fps: float = 60.0,
    ):
        if not (isinstance(port, int) and 0 <= port < 65536):
            raise ValueError(f"port must be an int in [0, 65535], got {port!r}")
        if not max_fps > 0:
            raise ValueError(f"max_fps must be > 0, got {max_fps!r}")
        viser = _import_viser()
        self._viser = viser
        self.server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.scene.add_grid(
            "/ground",
            width=20.0,
            height=20.0,
            cell_size=0.5,
            plane="xy",
            cell_color=(150, 152, 158),
            section_color=(110, 112, 118),
        )
        self.server.scene.add_light_directional("/sun", intensity=1.5, wxyz=(0.92, 0.2, 0.3, 0.0))
        self._min_period = 1.0 / max_fps
        self._last_push = -np.inf
        self._signature: tuple | None = None
        self._nodes: list = []
        self._markers: dict[str, object] = {}
        self._plots: dict[str, tuple[list[str], object]] = {}
        self._history: dict[str, list[float]] = {}
        self._times: list[float] = []
        self._wall0: float | None = None
        self._sim_t = 0.0
        self._aimed = False

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.port}"

    def close(self) -> None:
        self.server.stop()

    # -- pacing -----------------------------------------------------------------------------------
    def tick(self, dt: float) -> None:
        """Advances simulated time by ``dt`` and sleeps until wall-clock time has caught up."""
        now = _time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - self._sim_t
        self._sim_t += dt
        ahead = self._sim_t - (now - self._wall0)
        if ahead > 0:
            _time.sleep(ahead)
        elif ahead < -0.25:
            self._wall0 = now - self._sim_t  # fell behind (e.g. paused): resync, don't race

    # -- the scene --------------------------------------------------------------------------------
    def show(
        self, rows, info: Mapping[str, float] | None = None, t: float | None = None, target=None
    ) -> bool:
        """Mirrors the primitive rows in the browser and records ``info``; returns whether the browser
        was updated (at most ``max_fps`` times per second). The first ``target`` (the point the env's
        camera tracks) places the browser's initial camera beside it, looking along the cylinder axis."""
        rows = check_rows(rows)
        if target is not None and not self._aimed:
            target = np.asarray(target, dtype=np.float64)
            if target.shape != (3,):
                raise ValueError(f"target must have shape (3,), got {target.shape}")
            self.server.initial_camera.look_at = target
            self.server.initial_camera.position = target + np.array([0.8, -3.6, 0.9])
            self._aimed = True
        rows = rows[rows[:, 0] >= 0]  # padding of recordings
        if info is not None:
            self._record(info, t)
        now = _time.perf_counter()
        if now - self._last_push < self._min_period:
            return False
        self._last_push = now
        with self.server.atomic():
            signature = tuple(int(k) for k in rows[:, 0])
            if signature != self._signature:
                self._rebuild(rows)
                self._signature = signature
            for node, row in zip(self._nodes, rows, strict=True):
                self._update(node, row)
            if info is not None:
                self._update_markers(info)
                self._update_plots()
        self.server.flush()
        return True

    def reset_history(self) -> None:
        self._history.clear()
        self._times.clear()
        for _, plot in self._plots.values():
            plot.remove()
        self._plots.clear()

    def _rebuild(self, rows: np.ndarray) -> None:
        for node in self._nodes:
            node["root"].remove()  # with its children
        self._nodes = [self._create(k, row) for k, row in enumerate(rows)]

    def _create(self, k: int, row: np.ndarray) -> dict:
        scene = self.server.scene
        kind = int(row[0])
        name = f"/geta/p{k}"
        color = _color(row)
        opacity = None if row[14] >= 1.0 else float(row[14])
        root = scene.add_frame(name, show_axes=False)
        handles = [root]
        node = {"kind": kind, "root": root, "handles": handles, "size": None}
        if kind == SPHERE:
            handles.append(scene.add_icosphere(f"{name}/s", radius=1.0, color=color, opacity=opacity))
        elif kind == CUBOID:
            handles.append(
                scene.add_box(f"{name}/b", color=color, dimensions=(1.0, 1.0, 1.0), opacity=opacity)
            )
        elif kind in (CAPSULE, CYLINDER):
            handles.append(
                scene.add_cylinder(
                    f"{name}/c", radius=1.0, height=1.0, color=color, opacity=opacity, wxyz=_Z_TO_Y
                )
            )
            if kind == CAPSULE:
                for end in ("a", "b"):
                    handles.append(
                        scene.add_icosphere(f"{name}/{end}", radius=1.0, color=color, opacity=opacity)
                    )
            else:
                # A dark bar along the side makes rolling visible, as the stripes do in rgb frames.
                dark = tuple(int(0.55 * c) for c in color)
                handles.append(scene.add_box(f"{name}/stripe", color=dark, dimensions=(1.0, 1.0, 1.0)))
        elif kind == ARROW:
            node["arrow_color"] = color
        else:
            raise ValueError(f"rows[{k}, 0] must be a primitive kind 0..4, got {row[0]}")
        return node

    def _update(self, node: dict, row: np.ndarray) -> None:
        kind = node["kind"]
        pos, wxyz, s = row[1:4], row[4:8], row[8:11]
        if kind == ARROW:
            # The arrow's shape changes with the force: draw it anew in world coordinates.
            tip = pos + self._rotate(wxyz, np.array([0.0, s[1], 0.0]))
            for h in node["handles"][1:]:
                h.remove()
            r = float(s[0])
            node["handles"][1:] = [
                self.server.scene.add_arrows(
                    f"{node['root'].name}/arrow",
                    points=np.array([[pos, tip]]),
                    colors=np.array([node["arrow_color"]], dtype=np.uint8),
                    shaft_radius=r,
                    head_radius=2.0 * r,
                    head_length=min(5.0 * r, 0.4 * float(s[1])),
                )
            ]
            return
        node["root"].position = pos
        node["root"].wxyz = wxyz
        size = tuple(s)
        if size == node["size"]:
            return
        node["size"] = size
        h = node["handles"]
        if kind == SPHERE:
            h[1].scale = float(s[0])
        elif kind == CUBOID:
            h[1].scale = tuple(2.0 * s)
        elif kind == CAPSULE:
            h[1].scale = (s[0], s[0], 2.0 * s[1])
            h[2].position, h[3].position = (0.0, -s[1], 0.0), (0.0, s[1], 0.0)
            h[2].scale = h[3].scale = float(s[0])
        elif kind == CYLINDER:
            h[1].scale = (s[0], s[0], 2.0 * s[1])
            h[2].scale = (0.12 * s[0], 2.0 * s[1] + 0.004, 0.12 * s[0])
            h[2].position = (s[0], 0.0, 0.0)

    @staticmethod
    def _rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
        q = np.asarray(wxyz)
        return _qmul(_qmul(q, np.concatenate([[0.0], v])), q * np.array([1.0, -1.0, -1.0, -1.0]))[1:]

    def _update_markers(self, info: Mapping[str, float]) -> None:
        for name, color in (("com", (240, 200, 30)), ("cop", (220, 30, 200))):
            keys = [f"{name}_{a}" for a in "xyz"]
            if not all(k in info for k in keys):
                continue
            p = np.array([float(info[k]) for k in keys])
            if name not in self._markers:
                self._markers[name] = self.server.scene.add_icosphere(
                    f"/markers/{name}", radius=0.03, color=color, position=p
                )
                self.server.scene.add_label(f"/markers/{name}/label", name.upper())
            self._markers[name].position = p

    # -- the panels -------------------------------------------------------------------------------
    def _record(self, info: Mapping[str, float], t: float | None) -> None:
        t = float(info.get("time", len(self._times))) if t is None else float(t)
        self._times.append(t)
        for k, v in info.items():
            if isinstance(v, bool | np.bool_):
                continue
            try:
                x = float(v)
            except (TypeError, ValueError):
                continue
            series = self._history.setdefault(k, [np.nan] * (len(self._times) - 1))
            series.append(x)
        n = len(self._times)
        for series in self._history.values():
            if len(series) < n:
                series.append(np.nan)
        if n > _HISTORY:
            del self._times[: n - _HISTORY]
            for series in self._history.values():
                del series[: n - _HISTORY]

    def _update_plots(self) -> None:
        uplot = self._viser.uplot
        t = np.asarray(self._times)
        for title, wants in _PANELS.items():
            keys = [k for k in self._history if wants(k)]
            if not keys:
                continue
            data = (t, *(np.asarray(self._history[k]) for k in keys))
            if title in self._plots and self._plots[title][0] == keys:
                self._plots[title][1].data = data
                continue
            if title in self._plots:
                self._plots[title][1].remove()
            palette = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"]
            series = (uplot.Series(label="t (s)"),) + tuple(
                uplot.Series(label=k, stroke=palette[i % len(palette)], width=1.5) for i, k in enumerate(keys)
            )
            plot = self.server.gui.add_uplot(
                data=data, series=series, title=title, aspect=2.0, scales={"x": {"time": False}}
            )
            self._plots[title] = (keys, plot)


def play(
    viewer: Viewer,
    primitives: np.ndarray,
    info: Mapping[str, Sequence[float]],
    times: np.ndarray,
    targets: np.ndarray | None = None,
    realtime: bool = True,
    loop: bool = False,
) -> None:
    """Plays a recorded episode in ``viewer``; a slider and a pause checkbox control it."""
    n = len(primitives)
    if n == 0:
        raise ValueError("the episode has no steps")
    gui = viewer.server.gui
    slider = gui.add_slider("step", min=0, max=n - 1, step=1, initial_value=0)
    paused = gui.add_checkbox("pause", initial_value=False)
    k = 0
    while True:
        if paused.value:
            k = int(slider.value)
            viewer.show(primitives[k])
            _time.sleep(0.05)
            continue
        step_info = {key: values[k] for key, values in info.items()}
        target = None if targets is None else targets[k]
        viewer.show(primitives[k], step_info, t=float(times[k]), target=target)
        slider.value = k
        if realtime and k + 1 < n:
            viewer.tick(float(times[k + 1] - times[k]))
        k += 1
        if k == n:
            if not loop:
                return
            k = 0
            viewer.reset_history()
