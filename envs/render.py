"""Render a lap to GIF or MP4 so a person can watch it: the reference driver, or a trained policy
(:func:`render_policy`, ``lyap-rl evaluate DIR --video lap.gif``).

``python -m lyap_rl.envs.render lap.gif [--fixed] [--camera top|chase]``
(MP4 needs the ``imageio-ffmpeg`` package; GIF works out of the box). Rendering
needs an OpenGL backend: ``MUJOCO_GL=egl`` (default) or ``MUJOCO_GL=osmesa``
(Debian package ``libosmesa6``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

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
    _write_video(Path(path), frames, holds, 30)
    return res


def _write_video(path: Path, frames: list, holds: list[float], fps: int) -> int:
    """Each frame shown for its hold: GIF frame durations, or (MP4) repeated at ``fps``; returns video frames."""
    if path.suffix.lower() == ".gif":
        imageio.mimsave(path, frames, duration=[1000 * d for d in holds], loop=0)  # ms per frame
        return len(frames)
    reps = [max(1, round(d * fps)) for d in holds]
    imageio.mimsave(path, [f for f, r in zip(frames, reps) for _ in range(r)], fps=fps)
    return sum(reps)


def _caption(frame, text: str):
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    draw.rectangle([0, 0, 8 + 7 * len(text), 16], fill=(0, 0, 0))
    draw.text((4, 3), text, fill=(255, 255, 0))
    return np.asarray(img)


def render_policy(agent, env, path: str | Path, *, seed: int = 0, fps: int = 30, size: tuple[int, int] = (240, 320),
                  camera: str = "chase") -> dict:
    """Drive one deterministic episode of ``agent`` on a racing env built by the trainer and write a video.

    Every decision's frame is shown for its hold duration D (GIF frame times, or repeated at ``fps`` for
    MP4), so the video plays at the simulated pace; the frame is captioned with D and the elapsed time.
    MP4 needs the ``imageio-ffmpeg`` package. Returns decisions, simulated time and lap completion.
    """
    path = Path(path)
    inner = env.unwrapped.env
    obs, info = env.reset(seed=seed)
    frames, holds, done = [], [], False
    while not done:
        obs, _, term, trunc, info = env.step(agent.act(obs, True))
        done = term or trunc
        frame = inner.physics.render(height=size[0], width=size[1], camera_id=camera)
        frames.append(_caption(frame, f"D = {info['duration']:.3f} s   t = {info['sim_time']:.2f} s"))
        holds.append(info["duration"])
    n = _write_video(path, frames, holds, fps)
    return {"decisions": len(frames), "sim_time": float(info["sim_time"]), "success": bool(info.get("success")),
            "video_frames": n, "path": str(path)}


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
