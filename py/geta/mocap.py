"""Motion-capture reference clips: load shipped clips or BVH / ASF+AMC / DeepMimic files.

All data is in metres and geta's world axes (x forward, y left, z up); rotations are local
(in the parent joint's frame; the root's in the world) as (w, x, y, z) quaternions. The parsing,
interpolation, forward kinematics, contact detection and foot correction run in Rust
(``env_core::mocap``); the shipped clips are embedded in the native module.

The CMU clips: "The data used in this project was obtained from mocap.cs.cmu.edu. The database
was created with funding from NSF EIA-0196217." The DeepMimic clips: X. B. Peng et al.,
"DeepMimic", SIGGRAPH 2018, via pybullet (zlib license).
"""

from __future__ import annotations

import os

from geta import _native

Motion = _native.Motion
#: A retargeted reference trajectory (``Motion.retarget(robot)``), as ``geta/MocapTrack-v0`` tracks it.
Reference = _native.Reference

#: Names of the contact-state codes returned by ``Motion.contacts()``: ``CONTACT_STATES[code]``.
CONTACT_STATES = ("none", "point", "edge", "face")


def clips() -> list[str]:
    """Names of the clips shipped with geta."""
    return [name for name, _ in _native.mocap_clips()]


def describe() -> dict[str, str]:
    """Shipped clip names with a one-line description of each."""
    return dict(_native.mocap_clips())


def load(
    name_or_path: str | os.PathLike[str],
    *,
    length_unit: float | None = None,
    drop_first_frame: bool | None = None,
    frame_time: float | None = None,
) -> Motion:
    """Load a shipped clip by name (see :func:`clips`) or a motion file by path.

    Files: ``.bvh`` (CMU iClone or cgspeed exports are recognised; other BVH files need
    ``length_unit``, metres per file unit; ``drop_first_frame`` overrides whether frame 0 is a
    T-pose to drop, default only for cgspeed), ``.amc`` (its skeleton ``<subject>.asf`` must be next
    to it; ``frame_time`` defaults to CMU's 1/120 s) and DeepMimic ``.txt`` / ``.json``.
    Raises ``ValueError`` naming the file, line and problem for a malformed file, and
    ``FileNotFoundError`` for a path that does not exist.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"name_or_path must be a clip name or a path, got {type(name_or_path).__name__}")
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, str) and text in clips():
        return _native.mocap_load_clip(text)
    if not os.path.exists(text):
        raise FileNotFoundError(
            f"{text!r} is neither a shipped clip ({', '.join(clips())}) nor an existing file"
        )
    return _native.mocap_load_file(
        text, length_unit=length_unit, drop_first_frame=drop_first_frame, frame_time=frame_time
    )


__all__ = ["CONTACT_STATES", "Motion", "Reference", "clips", "describe", "load"]
