"""Elastic-time-step testbeds (installed as ``lyap_rl.envs``).

MuJoCo needs an OpenGL backend only for rendering; default to headless EGL
(``MUJOCO_GL=osmesa`` also works, with Debian's ``libosmesa6``).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from .elastic import DurationSpec, ElasticEnvironment, elastic_suite  # noqa: E402
from .racing import RacingConfig, RacingEnvironment, make_racing  # noqa: E402
from .track import Track  # noqa: E402

__all__ = ["DurationSpec", "ElasticEnvironment", "RacingConfig", "RacingEnvironment", "Track", "elastic_suite", "make_racing"]

from .gym_adapter import make_racing_gym, make_suite_gym, register_all  # noqa: E402

register_all()
__all__ += ["make_racing_gym", "make_suite_gym", "register_all"]

from .point_mass import PointMassEnv  # noqa: E402

__all__ += ["PointMassEnv"]
