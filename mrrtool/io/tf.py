"""Transform maths: the graph of a log's transforms, the pose of one frame in another, the planar base.

A ``TransformGraph`` holds one ``Edge`` per recorded (parent, child) pair;
``TransformGraph.chain(parent, child)`` composes the edges between two frames into a
``PoseTrack``; ``resample`` and ``compose`` move tracks onto other stamps and frames;
``base_frames`` and ``planar`` give the ``base`` signal (x, y, yaw) of a chain such as odom ->
base_link. Nothing here opens a file: ``tf_read.py`` reads the transforms of an open container,
``poses.py`` a tool's track from a log file.

Rotations are ``scipy.spatial.transform.Rotation`` throughout (composition, inversion, slerp);
no quaternion algebra is written here. A chain runs on the stamps of its moving edge (the
dynamic edge with the most samples); every other dynamic edge is interpolated onto them
(positions linearly, rotations by slerp) and static edges are constant. Stamps are the header
stamps (the log time when a header has none), in ns; frame names lose a leading ``/``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BadInput, InvalidParameter

GAP_FACTOR = 10.0  # a step longer than this many median steps is a gap


@dataclass(frozen=True, eq=False)
class PoseTrack:
    """Poses of ``child`` in ``parent`` over time: stamps ``t_ns`` (N,), ``position`` (N, 3) m,
    ``rotation`` (a scipy ``Rotation`` holding N rotations), and where they came from."""

    parent: str
    child: str
    t_ns: np.ndarray
    position: np.ndarray
    rotation: Any  # scipy.spatial.transform.Rotation
    source: str = ""

    def __len__(self) -> int:
        return len(self.t_ns)

    def times(self, t0_ns: int) -> np.ndarray:
        """Stamps in seconds from ``t0_ns`` (the log's time origin)."""
        return (self.t_ns - int(t0_ns)) / 1e9


@dataclass
class Edge:
    """One recorded transform parent -> child: stamped samples, static when it never changes."""

    parent: str
    child: str
    topic: str
    t_ns: np.ndarray
    position: np.ndarray
    quat: np.ndarray  # (N, 4) x, y, z, w
    static: bool

    @property
    def moving(self) -> bool:
        return not self.static and len(self.t_ns) > 1

    @classmethod
    def from_samples(cls, key: tuple[str, str], samples: list, static: bool, source: str) -> Edge:
        """The edge ``key`` (parent, child) from ``(stamp ns, topic, [x, y, z, qx, qy, qz, qw])``
        samples: sorted by stamp, a repeated stamp keeping its last sample; static when ``static``
        or with one sample. A non-finite value or a zero quaternion is bad input."""
        samples.sort(key=lambda s: s[0])
        t_ns = np.array([s[0] for s in samples], dtype=np.int64)
        vals = np.array([s[2] for s in samples], dtype=float)
        keep = np.append(t_ns[1:] != t_ns[:-1], True)  # last sample of a repeated stamp
        t_ns, vals = t_ns[keep], vals[keep]
        norm = np.linalg.norm(vals[:, 3:], axis=1)
        bad = ~np.isfinite(vals).all(axis=1) | ~(norm > 1e-6)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise BadInput(f"{source}: transform {key[0]} -> {key[1]} ({samples[0][1]}): {int(bad.sum())} sample(s) "
                           f"with a non-finite value or a zero quaternion, first {vals[k].tolist()}")
        return cls(key[0], key[1], samples[0][1], t_ns, vals[:, :3], vals[:, 3:], static or len(t_ns) == 1)


class TransformGraph:
    """The transforms of one log, as a graph of frames (see the module docstring)."""

    def __init__(self, edges: Iterable[Edge], source: str):
        self.source = source
        self.edges = {(e.parent, e.child): e for e in edges}

    @property
    def frames(self) -> list[str]:
        return sorted({f for key in self.edges for f in key})

    def chain(self, parent: str, child: str) -> PoseTrack:
        """The pose of ``child`` in ``parent`` on the stamps of the chain's moving edge.

        Raises ``BadInput`` naming the source when a frame is absent (listing the frames present),
        when no chain joins the two frames (saying which frames each side reaches), or when a
        moving edge of the chain has gaps (listing them).
        """
        from scipy.spatial.transform import Rotation

        parent, child = frame_name(parent), frame_name(child)
        for name in (parent, child):
            if name not in self.frames:
                raise BadInput(f"{self.source}: frame {name!r} is not in the recorded transforms; "
                               f"frames present: {', '.join(self.frames) or 'none'}")
        steps = self._path(parent, child)
        moving = [e for e, _ in steps if e.moving]
        for e in moving:
            check_gaps(e.t_ns, f"{self.source}: transform {e.parent} -> {e.child} ({e.topic})")
        if moving:
            base = max(moving, key=lambda e: len(e.t_ns))
            lo = max(int(e.t_ns[0]) for e in moving)
            hi = min(int(e.t_ns[-1]) for e in moving)
            t_ns = base.t_ns[(base.t_ns >= lo) & (base.t_ns <= hi)]
            if t_ns.size == 0:
                spans = "; ".join(f"{e.parent} -> {e.child} {_span(e.t_ns)}" for e in moving)
                raise BadInput(f"{self.source}: the moving transforms between {parent!r} and {child!r} "
                               f"never overlap in time: {spans}")
        else:
            t_ns = steps[0][0].t_ns[-1:] if steps else np.zeros(1, dtype=np.int64)
        n = len(t_ns)
        pos = np.zeros((n, 3))
        rot = Rotation.identity(n)
        for edge, forward in steps:
            p, r = _edge_at(edge, t_ns)
            if not forward:
                r = r.inv()
                p = -r.apply(p)
            pos = pos + rot.apply(p)
            rot = rot * r
        return PoseTrack(parent, child, np.asarray(t_ns, dtype=np.int64), pos, rot, self.source)

    def default_base(self, child: str) -> str:
        """``base_link`` when recorded, else the root of the tree above ``child``."""
        if "base_link" in self.frames:
            return "base_link"
        parents = {c: p for p, c in self.edges}
        frame, seen = frame_name(child), set()
        while frame in parents and frame not in seen:
            seen.add(frame)
            frame = parents[frame]
        return frame

    def _path(self, parent: str, child: str) -> list[tuple[Edge, bool]]:
        """The edges from ``parent`` to ``child`` (breadth first), each with its direction."""
        links: dict[str, list[tuple[str, Edge, bool]]] = {}
        for e in self.edges.values():
            links.setdefault(e.parent, []).append((e.child, e, True))
            links.setdefault(e.child, []).append((e.parent, e, False))
        came: dict[str, tuple[str, Edge, bool] | None] = {parent: None}
        todo = deque([parent])
        while todo:
            f = todo.popleft()
            for nxt, e, fwd in links.get(f, []):
                if nxt not in came:
                    came[nxt] = (f, e, fwd)
                    todo.append(nxt)
        if child not in came:
            reach_child = self._component(child, links)
            raise BadInput(f"{self.source}: no transform chain from {parent!r} to {child!r}: the chain breaks "
                           f"between {{{', '.join(sorted(came))}}} (connected to {parent!r}) and "
                           f"{{{', '.join(sorted(reach_child))}}} (connected to {child!r})")
        steps = []
        f = child
        while (prev := came[f]) is not None:
            steps.append((prev[1], prev[2]))
            f = prev[0]
        return steps[::-1]

    @staticmethod
    def _component(start: str, links: dict) -> set[str]:
        seen, todo = {start}, [start]
        while todo:
            for nxt, _, _ in links.get(todo.pop(), []):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen


def resample(track: PoseTrack, t_ns: np.ndarray) -> PoseTrack:
    """``track`` at the stamps ``t_ns`` (linear positions, slerp rotations; constant if it has
    one sample); stamps outside its span are refused (``BadInput``)."""
    from scipy.spatial.transform import Slerp

    t_ns = np.asarray(t_ns, dtype=np.int64)
    if len(track) == 1:
        return PoseTrack(track.parent, track.child, t_ns, np.tile(track.position, (len(t_ns), 1)),
                         track.rotation[np.zeros(len(t_ns), dtype=int)], track.source)
    if t_ns.size and (t_ns[0] < track.t_ns[0] or t_ns[-1] > track.t_ns[-1]):
        raise BadInput(f"{track.source}: transform {track.parent} -> {track.child} covers {_span(track.t_ns)}, "
                       f"needed over {_span(t_ns)}")
    ts, tq = (track.t_ns - track.t_ns[0]) / 1e9, (t_ns - track.t_ns[0]) / 1e9
    pos = np.column_stack([np.interp(tq, ts, track.position[:, k]) for k in range(3)])
    return PoseTrack(track.parent, track.child, t_ns, pos, Slerp(ts, track.rotation)(tq), track.source)


def compose(outer: PoseTrack, inner: PoseTrack) -> PoseTrack:
    """``inner`` (child in frame F) expressed in ``outer``'s parent (``outer``: F in that
    parent), on ``inner``'s stamps."""
    if outer.child != inner.parent:
        raise InvalidParameter("inner", f"starts at frame {inner.parent!r}, outer ends at {outer.child!r}")
    o = resample(outer, inner.t_ns)
    return PoseTrack(outer.parent, inner.child, inner.t_ns, o.position + o.rotation.apply(inner.position),
                     o.rotation * inner.rotation, inner.source)


BASE_PARENTS = ("odom", "map")
BASE_CHILDREN = ("base_link", "base_footprint")


def base_frames(graph: TransformGraph, parent: str | None = None, child: str | None = None) -> tuple[str, str]:
    """The frames of the base chain: ``parent``, else the first of ``BASE_PARENTS`` recorded
    (``odom`` if none is), and ``child``, else the first of ``BASE_CHILDREN`` (``base_link``)."""
    frames = set(graph.frames)
    parent = parent or next((f for f in BASE_PARENTS if f in frames), BASE_PARENTS[0])
    child = child or next((f for f in BASE_CHILDREN if f in frames), BASE_CHILDREN[0])
    return parent, child


def planar(track: PoseTrack) -> tuple[np.ndarray, np.ndarray]:
    """Planar base samples of a track: stamps (N,) ns and (N, 3) x, y (m), yaw (rad, in
    [-pi, pi]), the ``base`` signal of a ``JointLog``."""
    yaw = track.rotation.as_euler("ZYX")[:, 0]
    return track.t_ns, np.column_stack([track.position[:, 0], track.position[:, 1], yaw])


def check_gaps(t_ns: np.ndarray, what: str, factor: float = GAP_FACTOR) -> None:
    """Refuse a stream with gaps: a step longer than ``factor`` median steps (``BadInput``
    listing the first gaps, in seconds from the stream's start)."""
    if factor <= 1:
        raise InvalidParameter("factor", f"must be > 1, got {factor}")
    if len(t_ns) < 3:
        return
    dt = np.diff(t_ns)
    med = float(np.median(dt))
    big = np.flatnonzero(dt > factor * med)
    if big.size:
        t0 = int(t_ns[0])
        listed = ", ".join(f"{(t_ns[i] - t0) / 1e9:.3f}-{(t_ns[i + 1] - t0) / 1e9:.3f} s" for i in big[:5])
        more = f" and {big.size - 5} more" if big.size > 5 else ""
        raise BadInput(f"{what}: {big.size} gap(s) longer than {factor:g} x the median step of "
                       f"{med / 1e6:.3g} ms: {listed}{more} (from its first stamp)")


def _edge_at(edge: Edge, t_ns: np.ndarray):
    """Position (N, 3) and Rotation of an edge at ``t_ns``: constant if static, else interpolated."""
    from scipy.spatial.transform import Rotation

    keep = slice(None) if edge.moving else slice(-1, None)
    track = PoseTrack(edge.parent, edge.child, edge.t_ns[keep], edge.position[keep],
                      Rotation.from_quat(edge.quat[keep]), edge.topic)
    at = resample(track, t_ns)
    return at.position, at.rotation


def frame_name(name: Any) -> str:
    """A frame name as the graph keeps it: without a leading ``/``."""
    return str(name).lstrip("/")


def _span(t_ns: np.ndarray) -> str:
    return f"[{t_ns[0] / 1e9:.3f}, {t_ns[-1] / 1e9:.3f}] s"
