# Fragment of geta/_native.pyi (tracking area): step 1 of the motion tracker.
import numpy as np
import numpy.typing as npt

class ContactForces:
    @property
    def forces(self) -> npt.NDArray[np.float64]: ...  # (N, 3)
    @property
    def wrench(self) -> npt.NDArray[np.float64]: ...  # (6,)
    @property
    def residual(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_time(self) -> float: ...

def contact_forces(
    G: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    mu: float | npt.NDArray[np.float64],
    method: str = "algorithm1",
    minimize: str | None = None,
    norm: str = "normal",
) -> ContactForces: ...
