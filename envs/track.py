"""Closed race track built from straights and circular arcs.

The centreline is a chain of segments ``("straight", length)`` and
``("arc", radius, angle)`` (angle in radians, positive = left turn). The turn
angles must sum to ``2 pi``; the last two straights are solved for so that the
chain closes exactly (a 2x2 linear system), which makes hand-designed tracks
exact rather than approximately closed.

Progress follows TMRL's rule: the centreline is resampled to path points
every ``spacing`` metres (0.1 m), and the reward of a decision is the number of
points passed since the previous decision divided by 100.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Segment = tuple  # ("straight", L) | ("arc", R, angle)


def _segment_points(x0: np.ndarray, heading: float, seg: Segment, step: float):
    """Sample one segment densely; return points (excluding start), end heading."""
    if seg[0] == "straight":
        length = float(seg[1])
        n = max(1, int(np.ceil(length / step)))
        s = np.linspace(0.0, length, n + 1)[1:]
        d = np.array([np.cos(heading), np.sin(heading)])
        pts = x0[None, :] + s[:, None] * d[None, :]
        return pts, heading, np.zeros(n)
    if seg[0] == "arc":
        radius, angle = float(seg[1]), float(seg[2])
        length = radius * abs(angle)
        n = max(1, int(np.ceil(length / step)))
        sign = np.sign(angle)
        # centre of the turn lies to the left (sign>0) or right of the heading
        centre = x0 + sign * radius * np.array([-np.sin(heading), np.cos(heading)])
        phi = np.linspace(0.0, angle, n + 1)[1:]
        start_ang = heading - sign * np.pi / 2
        ang = start_ang + phi
        pts = centre[None, :] + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return pts, heading + angle, np.full(n, sign / radius)
    raise ValueError(f"unknown segment kind {seg[0]!r}; allowed: 'straight', 'arc'")


def _end_of_chain(segments: list[Segment]) -> tuple[np.ndarray, float]:
    x = np.zeros(2)
    h = 0.0
    for seg in segments:
        if seg[0] == "straight":
            x = x + seg[1] * np.array([np.cos(h), np.sin(h)])
        else:
            r, a = seg[1], seg[2]
            s = np.sign(a)
            c = x + s * r * np.array([-np.sin(h), np.cos(h)])
            ang = h - s * np.pi / 2 + a
            x = c + r * np.array([np.cos(ang), np.sin(ang)])
            h = h + a
    return x, h


def close_chain(segments: list[Segment], free: tuple[int, int]) -> list[Segment]:
    """Solve the lengths of the two straights at indices ``free`` so the chain closes.

    Parameters
    ----------
    segments
        Segment list whose turn angles sum to ``2 pi``.
    free
        Indices of two non-parallel straights whose lengths are unknowns.

    Returns
    -------
    list
        A copy of ``segments`` with the two lengths replaced; raises ValueError if
        the solution has a non-positive length (the design cannot close).
    """
    total_turn = sum(s[2] for s in segments if s[0] == "arc")
    if not np.isclose(total_turn, 2 * np.pi):
        raise ValueError(f"segments: turn angles sum to {total_turn:.4f}, must be 2*pi")
    segs = list(segments)
    for i in free:
        if segs[i][0] != "straight":
            raise ValueError(f"free: segment {i} is not a straight")
        segs[i] = ("straight", 0.0)
    base, _ = _end_of_chain(segs)
    cols = []
    for i in free:
        probe = list(segs)
        probe[i] = ("straight", 1.0)
        cols.append(_end_of_chain(probe)[0] - base)
    lengths = np.linalg.solve(np.stack(cols, axis=1), -base)
    if np.any(lengths <= 0):
        raise ValueError(f"free: closing lengths {lengths} are not positive; redesign the track")
    for i, length in zip(free, lengths):
        segs[i] = ("straight", float(length))
    return segs


# A counter-clockwise circuit: seven corners of distinct radii (4.0 m hairpin ...
# 14 m sweeper) joined by straights. The last two straights are solved to close it.
DEFAULT_SEGMENTS: list[Segment] = [
    ("straight", 22.0),
    ("arc", 9.0, np.pi / 2),
    ("straight", 20.0),  # solved
    ("arc", 5.0, np.pi / 2),
    ("straight", 5.0),
    ("arc", 4.0, -np.pi / 2),
    ("straight", 4.0),
    ("arc", 4.0, np.pi),  # hairpin: full throttle fails here
    ("straight", 8.0),
    ("arc", 6.5, -np.pi / 2),
    ("straight", 6.0),
    ("arc", 14.0, np.pi / 2),
    ("straight", 10.0),
    ("arc", 7.0, np.pi / 2),
    ("straight", 10.0),  # solved
]
DEFAULT_FREE = (2, 14)


@dataclass
class Track:
    """Centreline, path points, curvature and walls of a closed track.

    Attributes
    ----------
    points : (N, 2) array
        Path points every ``spacing`` metres, ``points[0]`` on the start line.
    headings : (N,) array
        Tangent direction at each path point (rad).
    curvature : (N,) array
        Signed curvature 1/R at each path point (0 on straights).
    length : float
        Centreline length (m); ``N = round(length / spacing)``.
    """

    segments: list[Segment] = field(default_factory=lambda: close_chain(DEFAULT_SEGMENTS, DEFAULT_FREE))
    width: float = 3.5
    spacing: float = 0.1

    def __post_init__(self) -> None:
        if not self.width > 0:
            raise ValueError(f"width must be > 0, got {self.width}")
        if not self.spacing > 0:
            raise ValueError(f"spacing must be > 0, got {self.spacing}")
        dense, curv = [np.zeros((1, 2))], [np.zeros(1)]
        x, h = np.zeros(2), 0.0
        fine = 0.01
        for seg in self.segments:
            pts, h, k = _segment_points(x, h, seg, fine)
            dense.append(pts)
            curv.append(k)
            x = pts[-1]
        dense_pts = np.concatenate(dense)
        dense_k = np.concatenate(curv)
        if np.linalg.norm(dense_pts[-1] - dense_pts[0]) > 1e-6:
            raise ValueError("segments: the chain does not close; use close_chain()")
        seglen = np.linalg.norm(np.diff(dense_pts, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seglen)])
        self.length = float(s[-1])
        n = int(round(self.length / self.spacing))
        s_new = np.arange(n) * (self.length / n)
        self.points = np.stack([np.interp(s_new, s, dense_pts[:, 0]), np.interp(s_new, s, dense_pts[:, 1])], axis=1)
        nxt = np.roll(self.points, -1, axis=0) - self.points
        self.headings = np.arctan2(nxt[:, 1], nxt[:, 0])
        self._normals = np.stack([-np.sin(self.headings), np.cos(self.headings)], axis=1)
        self.curvature = np.interp(s_new, s, dense_k)
        self.arclength = s_new
        self._check_no_self_intersection()

    @property
    def n_points(self) -> int:
        return len(self.points)

    def _check_no_self_intersection(self) -> None:
        # Points more than a track width apart along the centreline must be more
        # than a track width (plus wall room) apart in the plane.
        pts = self.points[::5]
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
        idx = np.arange(len(pts)) * 5 * self.spacing
        along = np.abs(idx[:, None] - idx[None, :])
        along = np.minimum(along, self.length - along)
        near = along > 2.5 * self.width
        if np.any(d[near] < 1.3 * self.width):
            raise ValueError("segments: the track overlaps itself")

    def normals(self) -> np.ndarray:
        """Left-pointing unit normals at the path points."""
        return self._normals

    def wall_segments(self, max_chord: float = 2.0, max_angle: float = np.deg2rad(12)) -> list[tuple[np.ndarray, np.ndarray]]:
        """Left and right wall polylines as (start, end) pairs.

        Straights are single segments; arcs are split so that no chord exceeds
        ``max_angle`` of turn, keeping the geom count (and ray casting cost) low.
        """
        walls = []
        half = self.width / 2
        x, h = np.zeros(2), 0.0
        for seg in self.segments:
            if seg[0] == "straight":
                n = max(1, int(np.ceil(seg[1] / 25.0)))
                pieces = [("straight", seg[1] / n)] * n
            else:
                n = max(1, int(np.ceil(abs(seg[2]) / max_angle)))
                pieces = [("arc", seg[1], seg[2] / n)] * n
            for p in pieces:
                x1, h1 = _end_of_chain([p])
                # transform local end into global frame
                rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
                x_end = x + rot @ x1
                h_end = h + h1
                for side in (+1, -1):
                    n0 = side * half * np.array([-np.sin(h), np.cos(h)])
                    n1 = side * half * np.array([-np.sin(h_end), np.cos(h_end)])
                    walls.append((x + n0, x_end + n1))
                x, h = x_end, h_end
        return walls

    def nearest_ahead(self, xy: np.ndarray, idx: int, window: int) -> int:
        """Index of the path point nearest ``xy`` among ``idx .. idx+window`` (cyclic, unwrapped)."""
        cand = np.arange(idx, idx + window + 1)
        pts = self.points[cand % self.n_points]
        d2 = np.sum((pts - xy[None, :]) ** 2, axis=1)
        return int(cand[np.argmin(d2)])

    def lateral_error(self, xy: np.ndarray, idx: int) -> float:
        """Signed distance of ``xy`` left of the centreline at path point ``idx``."""
        i = idx % self.n_points
        return float(np.dot(xy - self.points[i], self._normals[i]))
