"""Find robot description files: the project's own BRUCE model and example-robot-data's robots.

example-robot-data >= 6 ships data only (no Python module). Its files are installed by cmeel under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. Set ``EXAMPLE_ROBOT_DATA_DIR`` to override.
"""

from __future__ import annotations

import os
import site
import sys
from pathlib import Path

from ..exceptions import RobotNotFound

_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def project_robots_dir() -> Path:
    """Directory holding the project's own robot models (``robots/`` in the repo or the wheel)."""
    candidates = [_PACKAGE_DIR / "robots", _PACKAGE_DIR.parents[1] / "robots"]
    for cand in candidates:
        if (cand / "bruce" / "bruce.urdf").is_file():
            return cand
    raise RobotNotFound("bruce", [f"(robots/ searched in {', '.join(map(str, candidates))})"])


def example_robot_data_dir() -> Path:
    """The ``robots`` directory of the installed example-robot-data.

    Raises:
        RobotNotFound: example-robot-data is not installed.
    """
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    roots = [Path(env)] if env else []
    paths = list(sys.path) + list(site.getsitepackages()) + [site.getusersitepackages()]
    roots += [Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" for p in paths if p]
    roots += [Path(sys.prefix) / "share" / "example-robot-data" / "robots"]
    for root in roots:
        if root.is_dir():
            return root
    raise RobotNotFound("example-robot-data", ["pip install example-robot-data"])
