# Stub fragment of geta._native for rendering, scene export and replay (merge into _native.pyi).
import numpy as np
import numpy.typing as npt

EXPORT_ROW: int

class Env:
    @property
    def camera_distance(self) -> float: ...
    def scene(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The primitives `render` would draw, shape (n, 15), and the camera target, shape (3,)."""

def render_rows(
    rows: npt.NDArray[np.float64],
    target: tuple[float, float, float],
    width: int = 480,
    height: int = 480,
    camera: str = "side",
    distance: float = 4.5,
) -> npt.NDArray[np.uint8]: ...
