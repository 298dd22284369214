"""Render a reference-driver lap to GIF or MP4 so a person can watch it.

``python -m lyap_rl.envs.render lap.gif [--fixed] [--camera top|chase]``
(MP4 needs the ``imageio-ffmpeg`` package; GIF works out of the box). Rendering
needs an OpenGL backend: ``MUJOCO_GL=egl`` (default) or ``MUJOCO_GL=osmesa``
(Debian package ``libosmesa6``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import imageio.v2 as imageio

from .driver import LapResult, ReferenceDriver, drive_lap
from .racing import RacingConfig, make_racing


def render_lap(path: str | Path, *, elastic: bool = True, camera: str = "chase", size: tuple[int, int] = (240, 320),
               seed: int = 0) -> LapResult:
    """Drive one lap with the reference driver and write every decision's frame to ``path``.

    Frames are shown for their hold duration, so the video plays in simulated real time.
    """
    env = make_racing(RacingConfig(fixed_rate_hz=None if elastic else 20.0), seed=seed)
    frames: list = []
    holds: list = []
    res = drive_lap(env, ReferenceDriver(env, elastic=elastic), frames,
                    {"height": size[0], "width": size[1], "camera_id": camera}, holds)
    path = Path(path)
    if path.suffix.lower() == ".gif":
        imageio.mimsave(path, frames, duration=[1000 * d for d in holds], loop=0)  # ms per frame
    else:
        # constant-rate video: repeat each frame for its hold at 30 fps
        reps = [max(1, round(d * 30)) for d in holds]
        imageio.mimsave(path, [f for f, r in zip(frames, reps) for _ in range(r)], fps=30)
    return res


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("path")
    p.add_argument("--fixed", action="store_true", help="20 Hz instead of the elastic rule")
    p.add_argument("--camera", default="chase", choices=["top", "chase"])
    a = p.parse_args(argv)
    res = render_lap(a.path, elastic=not a.fixed, camera=a.camera)
    print(f"lap completed={res.lap_completed} time={res.lap_time:.2f} s decisions={res.decisions} -> {a.path}")


if __name__ == "__main__":
    main()
