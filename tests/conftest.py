import os

os.environ.setdefault("MUJOCO_GL", "egl")

from hypothesis import settings  # noqa: E402

# no per-example deadline: a test asserts properties, not speed (speed is the benchmarks' job), and a loaded
# machine must not fail it
settings.register_profile("lyap_rl", deadline=None)
settings.load_profile("lyap_rl")
