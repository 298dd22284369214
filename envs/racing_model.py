"""MJCF model of the racing testbed: a four-wheeled car on a walled track.

The car is a free-floating chassis with four sphere wheels on spin hinges; the
front wheels sit on steering hinges driven by position servos (Ackermann
geometry is not modelled: both front wheels take the same angle). Drive is
rear-wheel, a DC-motor-like torque ``ctrl * (T0 - k * omega)`` so top speed
is finite; brakes are viscous per wheel, ``-ctrl * kb * omega``. Grip comes from
MuJoCo's Coulomb contact friction, so the cornering speed of a turn of radius R
is bounded by about ``sqrt(mu g R)``: speed must be managed before corners.
Walls have a higher contact ``priority`` and low friction, so touching them is
allowed but costs speed, as in the game.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .track import Track

N_BEAMS = 19
LIDAR_RANGE = 20.0  # m; beams that hit nothing read this value
LIDAR_HEIGHT = 0.28  # above the ground, clear of the wheels


@dataclass(frozen=True)
class CarParams:
    """Physical constants of the car (SI units)."""

    chassis_half: tuple[float, float, float] = (0.40, 0.18, 0.05)
    chassis_mass: float = 10.0
    wheel_radius: float = 0.10
    wheel_mass: float = 0.5
    wheelbase_half: float = 0.30
    track_half: float = 0.24
    max_steer: float = 0.45  # rad
    drive_torque: float = 1.6  # N m per rear wheel at standstill
    top_wheel_speed: float = 110.0  # rad/s where drive torque vanishes (11 m/s)
    brake_gain: float = 0.06  # N m s per wheel at full brake
    grip: float = 1.0  # tyre friction coefficient
    wall_friction: float = 0.15


def _wall_geoms(track: Track, height: float = 0.35, thickness: float = 0.15) -> str:
    out = []
    for i, (a, b) in enumerate(track.wall_segments()):
        c = (a + b) / 2
        d = b - a
        half_len = np.linalg.norm(d) / 2 + thickness / 2  # overlap joints
        yaw = np.arctan2(d[1], d[0])
        out.append(
            f'<geom name="wall{i}" class="wall" type="box" pos="{c[0]:.5f} {c[1]:.5f} {height / 2:.3f}" '
            f'size="{half_len:.5f} {thickness / 2:.3f} {height / 2:.3f}" euler="0 0 {yaw:.6f}"/>'
        )
    return "\n    ".join(out)


def _lidar_sites() -> str:
    out = []
    for k, ang in enumerate(np.linspace(-np.pi / 2, np.pi / 2, N_BEAMS)):
        # rangefinders look along the site's +z axis: rotate z onto the beam direction
        out.append(
            f'<site name="lidar{k}" pos="0.25 0 {LIDAR_HEIGHT - 0.15:.3f}" size="0.01" '
            f'zaxis="{np.cos(ang):.6f} {np.sin(ang):.6f} 0" group="4"/>'
        )
    return "\n      ".join(out)


def _lidar_sensors() -> str:
    return "\n    ".join(
        f'<rangefinder name="lidar{k}" site="lidar{k}" cutoff="{LIDAR_RANGE}"/>' for k in range(N_BEAMS)
    )


def build_mjcf(track: Track, car: CarParams = CarParams(), physics_dt: float = 1 / 300) -> str:
    """Return the MJCF XML string of the car on ``track``."""
    cx, cy, cz = car.chassis_half
    r = car.wheel_radius
    x0, y0 = track.points[0]
    yaw0 = track.headings[0]
    z0 = r + 0.05
    kb = car.brake_gain
    wheels = []
    for name, x, y, steered in (
        ("fl", car.wheelbase_half, car.track_half, True),
        ("fr", car.wheelbase_half, -car.track_half, True),
        ("rl", -car.wheelbase_half, car.track_half, False),
        ("rr", -car.wheelbase_half, -car.track_half, False),
    ):
        wheel = (
            f'<body name="{name}_wheel" pos="0 0 0"><joint name="{name}_spin" type="hinge" axis="0 1 0" damping="0.002"/>'
            f'<geom name="{name}_tyre" class="tyre" type="sphere" size="{r}" mass="{car.wheel_mass}"/></body>'
        )
        if steered:
            body = (
                f'<body name="{name}_knuckle" pos="{x} {y} {r - z0:.4f}">'
                f'<joint name="{name}_steer" type="hinge" axis="0 0 1" range="{-car.max_steer} {car.max_steer}" '
                f'damping="0.5" armature="0.01"/>'
                f'<geom type="sphere" size="0.02" mass="0.1" contype="0" conaffinity="0" group="3"/>{wheel}</body>'
            )
        else:
            body = wheel.replace('pos="0 0 0"', f'pos="{x} {y} {r - z0:.4f}"', 1)
        wheels.append(body)
    floor_size = 2 * max(np.abs(track.points).max(), 10.0) + 20
    centre = (track.points.max(axis=0) + track.points.min(axis=0)) / 2
    extent = float(np.ptp(track.points, axis=0).max()) + 2 * track.width
    cam_height = 0.5 * extent / np.tan(np.deg2rad(30)) * 1.05  # fovy 60: the whole track in view
    return f"""<mujoco model="elastic_racing">
  <compiler angle="radian"/>
  <option timestep="{physics_dt!r}" integrator="implicitfast" cone="elliptic"/>
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="0"/></visual>
  <default>
    <geom friction="{car.grip} 0.005 0.0001" solref="0.01 1"/>
    <default class="tyre"><geom condim="3" contype="2" conaffinity="1" rgba="0.1 0.1 0.1 1"/></default>
    <default class="wall"><geom priority="1" friction="{car.wall_friction} 0.005 0.0001" rgba="0.8 0.3 0.2 1"/></default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="40 40"/>
  </asset>
  <worldbody>
    <light pos="{centre[0]:.2f} {centre[1]:.2f} 60" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="{centre[0]:.2f} {centre[1]:.2f} 0" size="{floor_size:.1f} {floor_size:.1f} 0.1" material="grid"/>
    <camera name="top" pos="{centre[0]:.2f} {centre[1]:.2f} {cam_height:.1f}" xyaxes="1 0 0 0 1 0" fovy="60"/>
    <site name="start_line" type="box" pos="{x0:.4f} {y0:.4f} 0.002" size="0.05 {track.width / 2:.3f} 0.002" euler="0 0 {yaw0:.5f}" rgba="1 1 1 1"/>
    {_wall_geoms(track)}
    <body name="car" pos="{x0:.4f} {y0:.4f} {z0:.4f}" euler="0 0 {yaw0:.6f}">
      <freejoint name="car_root"/>
      <camera name="chase" pos="-2.5 0 1.2" xyaxes="0 -1 0 0.35 0 1" mode="track"/>
      <geom name="chassis" type="box" size="{cx} {cy} {cz}" mass="{car.chassis_mass}" contype="2" conaffinity="1" rgba="0.1 0.4 0.9 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      {_lidar_sites()}
      {''.join(wheels)}
    </body>
  </worldbody>
  <actuator>
    <position name="steer_fl" joint="fl_steer" kp="40" kv="1" ctrlrange="{-car.max_steer} {car.max_steer}"/>
    <position name="steer_fr" joint="fr_steer" kp="40" kv="1" ctrlrange="{-car.max_steer} {car.max_steer}"/>
    <general name="drive_rl" joint="rl_spin" gaintype="affine" gainprm="{car.drive_torque} 0 {-car.drive_torque / car.top_wheel_speed:.6f}" ctrlrange="0 1"/>
    <general name="drive_rr" joint="rr_spin" gaintype="affine" gainprm="{car.drive_torque} 0 {-car.drive_torque / car.top_wheel_speed:.6f}" ctrlrange="0 1"/>
    <general name="brake_fl" joint="fl_spin" gaintype="affine" gainprm="0 0 {-kb}" ctrlrange="0 1"/>
    <general name="brake_fr" joint="fr_spin" gaintype="affine" gainprm="0 0 {-kb}" ctrlrange="0 1"/>
    <general name="brake_rl" joint="rl_spin" gaintype="affine" gainprm="0 0 {-kb}" ctrlrange="0 1"/>
    <general name="brake_rr" joint="rr_spin" gaintype="affine" gainprm="0 0 {-kb}" ctrlrange="0 1"/>
  </actuator>
  <sensor>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
    {_lidar_sensors()}
  </sensor>
</mujoco>
"""


def main() -> None:
    """Print the default model's MJCF (``python -m lyap_rl.envs.racing_model > envs/assets/elastic_racing.xml``)."""
    print(build_mjcf(Track()), end="")


if __name__ == "__main__":
    main()
