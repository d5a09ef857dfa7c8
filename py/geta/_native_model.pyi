# Fragment for _native.pyi (dyn branch): Robot.humanoid gained ``urdf_path``.
from os import PathLike

class Robot:
    @staticmethod
    def humanoid(feet: str = "flat", urdf_path: str | PathLike[str] | None = None) -> Robot: ...
