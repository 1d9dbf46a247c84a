"""Transform maths: the graph of a log's transforms, the pose of one frame in another, the planar base.

A ``TransformGraph`` holds one ``Edge`` per recorded (parent, child) pair;
``TransformGraph.chain(parent, child)`` composes the edges between two frames into a
``PoseTrack``; ``stream_track`` takes one recorded stream (a pose topic) the same way;
``resample`` and ``compose`` move tracks onto other stamps and frames; ``base_frames`` and
``planar`` give the ``base`` signal (x, y, yaw) of a chain such as odom -> base_link. Nothing
here opens a file: ``tf_read.py`` reads the transforms of an open container, ``poses.py`` a
tool's track from a log file.

Rotations are ``scipy.spatial.transform.Rotation`` throughout (composition, inversion, slerp);
no quaternion algebra is written here. A chain runs on the stamps of its moving edge (the
dynamic edge with the most samples); every other dynamic edge is interpolated onto them
(positions linearly, rotations by slerp) and static edges are constant. Stamps are the header
stamps (the log time when a header has none), in ns; frame names lose a leading ``/``.

Only what a track uses is checked. Given a ``window`` (seconds from ``t0_ns``, the log's time
origin) that is the timing stream's samples inside it and, of every stream, the samples that
bracket them: a gap among those (``find_gaps``: a step longer than ``GAP_FACTOR`` median steps)
is refused unless ``max_gap`` (s) accepts it — the accepted ones travel with the track
(``PoseTrack.gaps``, ``gap_notes``) — and so is a sample with a non-finite value. Gaps and bad
samples elsewhere in the recording do not matter.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import BadInput, InvalidParameter

GAP_FACTOR = 10.0  # a step longer than this many median steps is a gap
STILL_M, STILL_RAD = 1e-9, 1e-9  # a stream whose samples all stay this close to its first never changes
Window = tuple[float | None, float | None]


@dataclass(frozen=True)
class Gap:
    """A step longer than ``GAP_FACTOR`` median steps between two samples a track uses.

    ``interpolated``: the track interpolates the stream across it (False for the stream whose
    stamps the track runs on, which simply has no pose there). ``first_ns`` is the stream's first
    stamp, the origin of the times shown when the log's is not known.
    """

    what: str
    start_ns: int
    end_ns: int
    median_ns: float
    interpolated: bool
    first_ns: int

    @property
    def length_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9

    def describe(self, t0_ns: int | None = None) -> str:
        """``"transform a -> b (/tf) 5.962-8.519 s (2.557 s long)"``, times in s from ``t0_ns``
        (else from the stream's first stamp)."""
        origin = self.first_ns if t0_ns is None else int(t0_ns)
        return (f"{self.what} {(self.start_ns - origin) / 1e9:.3f}-{(self.end_ns - origin) / 1e9:.3f} s "
                f"({self.length_s:.3f} s long)")


@dataclass(frozen=True, eq=False)
class PoseTrack:
    """Poses of ``child`` in ``parent`` over time: stamps ``t_ns`` (N,), ``position`` (N, 3) m,
    ``rotation`` (a scipy ``Rotation`` holding N rotations), where they came from, and the gaps
    ``max_gap`` accepted in what it was made from."""

    parent: str
    child: str
    t_ns: np.ndarray
    position: np.ndarray
    rotation: Any  # scipy.spatial.transform.Rotation
    source: str = ""
    gaps: tuple[Gap, ...] = ()

    def __len__(self) -> int:
        return len(self.t_ns)

    def times(self, t0_ns: int) -> np.ndarray:
        """Stamps in seconds from ``t0_ns`` (the log's time origin)."""
        return (self.t_ns - int(t0_ns)) / 1e9


@dataclass
class Edge:
    """One recorded transform parent -> child (or a pose stream): stamped samples, static when it
    never changes.

    ``t_ns``, ``position``, ``quat`` hold the usable samples; ``bad_ns`` the stamps of those with a
    non-finite value or a zero quaternion (refused only where a track uses them), ``bad_values``
    their (M, 7) values; ``what`` names a pose stream in messages.
    """

    parent: str
    child: str
    topic: str
    t_ns: np.ndarray
    position: np.ndarray
    quat: np.ndarray  # (N, 4) x, y, z, w
    static: bool
    bad_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    bad_values: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    what: str = ""

    @property
    def moving(self) -> bool:
        return not self.static and len(self.t_ns) > 1

    @property
    def label(self) -> str:
        """``"transform a -> b (/tf)"`` (or ``what``), for messages."""
        return self.what or f"transform {self.parent} -> {self.child} ({self.topic})"

    @property
    def still(self) -> bool:
        """Whether every usable sample equals the first (within ``STILL_M`` m and ``STILL_RAD`` rad)."""
        from scipy.spatial.transform import Rotation

        if len(self.t_ns) < 2:
            return True
        if float(np.max(np.ptp(self.position, axis=0))) > STILL_M:
            return False
        rot = Rotation.from_quat(self.quat)
        return float(np.max((rot[0].inv() * rot).magnitude())) <= STILL_RAD

    @classmethod
    def from_samples(cls, key: tuple[str, str], samples: list, static: bool, what: str = "") -> Edge:
        """The edge ``key`` (parent, child) from ``(stamp ns, topic, [x, y, z, qx, qy, qz, qw])``
        samples: sorted by stamp, a repeated stamp keeping its last sample; static when ``static``
        or with one sample. Samples with a non-finite value or a zero quaternion are set apart
        (``bad_ns``): ``check_samples`` refuses them where a track uses them."""
        samples.sort(key=lambda s: s[0])
        t_ns = np.array([s[0] for s in samples], dtype=np.int64)
        vals = np.array([s[2] for s in samples], dtype=float)
        keep = np.append(t_ns[1:] != t_ns[:-1], True)  # last sample of a repeated stamp
        t_ns, vals = t_ns[keep], vals[keep]
        norm = np.linalg.norm(vals[:, 3:], axis=1)
        bad = ~np.isfinite(vals).all(axis=1) | ~(norm > 1e-6)
        return cls(key[0], key[1], samples[0][1], t_ns[~bad], vals[~bad, :3], vals[~bad, 3:],
                   static or len(t_ns) == 1, t_ns[bad], vals[bad], what)

    def check_samples(self, source: str, lo_ns: float | None = None, hi_ns: float | None = None,
                      t0_ns: int | None = None) -> None:
        """Refuse (``BadInput``) a bad sample stamped between ``lo_ns`` and ``hi_ns`` (None: open
        side); of an edge that does not move, any (it is used whole)."""
        hit = np.ones(len(self.bad_ns), dtype=bool)
        if self.moving:
            hit = (self.bad_ns >= (-np.inf if lo_ns is None else lo_ns)) & (self.bad_ns <= (np.inf if hi_ns is None else hi_ns))
        if hit.any():
            k = int(np.flatnonzero(hit)[0])
            origin = int(self.t_ns[0] if len(self.t_ns) else self.bad_ns[0]) if t0_ns is None else int(t0_ns)
            raise BadInput(f"{source}: {self.label}: {int(hit.sum())} sample(s) with a non-finite value or a zero "
                           f"quaternion where they are used, first at {(int(self.bad_ns[k]) - origin) / 1e9:.3f} s"
                           f"{' (from its first stamp)' if t0_ns is None else ''}: {self.bad_values[k].tolist()}")
        if not len(self.t_ns):
            raise BadInput(f"{source}: {self.label}: no sample with finite values and a non-zero quaternion")


class TransformGraph:
    """The transforms of one log, as a graph of frames (see the module docstring)."""

    def __init__(self, edges: Iterable[Edge], source: str):
        self.source = source
        self.edges = {(e.parent, e.child): e for e in edges}

    @property
    def frames(self) -> list[str]:
        return sorted({f for key in self.edges for f in key})

    def chain(self, parent: str, child: str, *, window: Window | None = None, t0_ns: int | None = None,
              max_gap: float | None = None, at_ns: np.ndarray | None = None) -> PoseTrack:
        """The pose of ``child`` in ``parent`` on the stamps of the chain's moving edge.

        ``window`` (t0, t1), s from ``t0_ns`` (either side None: open), keeps the stamps inside
        it; ``at_ns`` evaluates the chain at those stamps instead (every moving edge
        interpolated). Only the samples so used are checked (module docstring): a gap is refused
        unless ``max_gap`` (s) accepts it, a bad sample always. Times in messages are s from
        ``t0_ns`` (else from each stream's first stamp).

        Raises ``BadInput`` naming the source when a frame is absent (listing the frames present),
        when no chain joins the two frames (saying which frames each side reaches), when the
        moving edges never overlap in time or do not cover ``at_ns``, when the window holds no
        stamp of the chain, and for those gaps and bad samples.
        """
        from scipy.spatial.transform import Rotation

        parent, child = frame_name(parent), frame_name(child)
        steps = self._steps(parent, child)
        timing = None
        if at_ns is not None:
            t_ns = np.asarray(at_ns, dtype=np.int64)
        else:
            t_ns = self.timeline(parent, child)
            timing = self._timing(steps)
            if window is not None and timing is not None:
                t_ns = t_ns[in_window(t_ns, window, t0_ns)]
                if t_ns.size == 0:
                    raise no_pose_in_window(self.source, window, self.timeline(parent, child), t0_ns)
        gaps: list[Gap] = []
        for edge, _ in steps:
            if not edge.moving:
                edge.check_samples(self.source, t0_ns=t0_ns)
                continue
            if t_ns.size and (t_ns[0] < edge.t_ns[0] or t_ns[-1] > edge.t_ns[-1]):
                raise BadInput(f"{self.source}: {edge.label} covers {_span(edge.t_ns, t0_ns)}, needed over "
                               f"{_span(t_ns, t0_ns)}")
            used = bracket(edge.t_ns, t_ns)
            found = find_gaps(used, edge.label, interpolated=edge is not timing, first_ns=int(edge.t_ns[0]))
            if edge is timing:  # its own stamps: what matters is inside the window
                edge.check_samples(self.source, *window_ns(window, t0_ns), t0_ns)
                found = holes_in(found, window_ns(window, t0_ns))
            else:
                edge.check_samples(self.source, int(used[0]), int(used[-1]), t0_ns)
            gaps += found
        accepted = accept_gaps(gaps, max_gap, self.source, t0_ns, _scope(window, t_ns, t0_ns))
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
        return PoseTrack(parent, child, np.asarray(t_ns, dtype=np.int64), pos, rot, self.source, accepted)

    def timeline(self, parent: str, child: str) -> np.ndarray:
        """The stamps (ns) the chain runs on over the whole recording: its moving edge's, within
        the span every moving edge covers; one stamp for a chain without a moving edge.

        Raises ``BadInput`` as ``chain`` for absent frames, a broken chain and moving edges that
        never overlap in time.
        """
        parent, child = frame_name(parent), frame_name(child)
        steps = self._steps(parent, child)
        timing = self._timing(steps)
        if timing is None:
            first = steps[0][0].t_ns if steps else np.zeros(1, dtype=np.int64)
            return first[-1:]
        moving = [e for e, _ in steps if e.moving]
        lo = max(int(e.t_ns[0]) for e in moving)
        hi = min(int(e.t_ns[-1]) for e in moving)
        t_ns = timing.t_ns[(timing.t_ns >= lo) & (timing.t_ns <= hi)]
        if t_ns.size == 0:
            spans = "; ".join(f"{e.parent} -> {e.child} {_span(e.t_ns)}" for e in moving)
            raise BadInput(f"{self.source}: the moving transforms between {parent!r} and {child!r} "
                           f"never overlap in time: {spans}")
        return t_ns

    def static_reason(self, parent: str, child: str) -> str | None:
        """Why the pose of ``child`` in ``parent`` cannot change over the recording, or None when it
        can: the same frame; only static edges (on ``/tf_static``, or with one sample); moving edges
        whose samples never change. Raises ``BadInput`` as ``chain`` for absent frames and a broken
        chain."""
        parent, child = frame_name(parent), frame_name(child)
        steps = self._steps(parent, child)
        if parent == child:
            return "it joins a frame to itself"
        moving = [e for e, _ in steps if e.moving]
        if not moving:
            listed = ", ".join(f"{e.parent} -> {e.child} ({e.topic}, {_samples(len(e.t_ns))})" for e, _ in steps)
            return f"it holds only static transforms: {listed}"
        if all(e.still for e in moving):
            listed = ", ".join(f"{e.parent} -> {e.child} ({e.topic}, {len(e.t_ns)} equal samples)" for e in moving)
            return f"its transforms never change: {listed}"
        return None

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

    def _steps(self, parent: str, child: str) -> list[tuple[Edge, bool]]:
        for name in (parent, child):
            if name not in self.frames:
                raise BadInput(f"{self.source}: frame {name!r} is not in the recorded transforms; "
                               f"frames present: {', '.join(self.frames) or 'none'}")
        return self._path(parent, child)

    @staticmethod
    def _timing(steps: list[tuple[Edge, bool]]) -> Edge | None:
        """The moving edge whose stamps a chain runs on: the one with the most samples."""
        moving = [e for e, _ in steps if e.moving]
        return max(moving, key=lambda e: len(e.t_ns)) if moving else None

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


def stream_track(edge: Edge, source: str, *, window: Window | None = None, t0_ns: int | None = None,
                 max_gap: float | None = None) -> PoseTrack:
    """One recorded stream (a pose topic read into an ``Edge``) as a ``PoseTrack`` of its samples
    inside ``window``, checked as ``TransformGraph.chain`` checks its moving edge."""
    from scipy.spatial.transform import Rotation

    edge.check_samples(source, *window_ns(window, t0_ns), t0_ns)
    keep = np.ones(len(edge.t_ns), dtype=bool) if window is None else in_window(edge.t_ns, window, t0_ns)
    if not keep.any():
        raise no_pose_in_window(source, window or (None, None), edge.t_ns, t0_ns)
    used = edge.t_ns[keep]
    gaps = holes_in(find_gaps(bracket(edge.t_ns, used), edge.label, interpolated=False, first_ns=int(edge.t_ns[0])),
                    window_ns(window, t0_ns))
    accepted = accept_gaps(gaps, max_gap, source, t0_ns, _scope(window, used, t0_ns))
    return PoseTrack(edge.parent, edge.child, used, edge.position[keep], Rotation.from_quat(edge.quat[keep]),
                     source, accepted)


def in_window(t_ns: np.ndarray, window: Window, t0_ns: int | None) -> np.ndarray:
    """Which stamps lie in ``window`` (s from ``t0_ns``, either side None: open), by the same
    arithmetic as ``PoseTrack.times``."""
    t = (np.asarray(t_ns, dtype=np.int64) - int(t0_ns or 0)) / 1e9
    keep = np.ones(len(t), dtype=bool)
    if window[0] is not None:
        keep &= t >= float(window[0])
    if window[1] is not None:
        keep &= t <= float(window[1])
    return keep


def window_ns(window: Window | None, t0_ns: int | None) -> tuple[float | None, float | None]:
    """``window``'s sides in ns (None: open), for comparing stamps."""
    lo, hi = window or (None, None)
    origin = int(t0_ns or 0)
    return (None if lo is None else origin + float(lo) * 1e9), (None if hi is None else origin + float(hi) * 1e9)


def no_pose_in_window(source: str, window: Window, t_ns: np.ndarray, t0_ns: int | None) -> BadInput:
    """The error for a window that holds none of the stamps ``t_ns``."""
    t = (np.asarray(t_ns, dtype=np.int64) - int(t0_ns or 0)) / 1e9
    lo = t[0] if window[0] is None else float(window[0])
    hi = t[-1] if window[1] is None else float(window[1])
    return BadInput(f"{source}: estimation window {lo:.3f}:{hi:.3f} s holds no pose; the poses span "
                    f"{t[0]:.3f}:{t[-1]:.3f} s")


def bracket(t_ns: np.ndarray, at_ns: np.ndarray) -> np.ndarray:
    """The stamps of sorted ``t_ns`` that an interpolation onto sorted ``at_ns`` uses: from the last
    one before the first of ``at_ns`` to the first one after its last (fewer at the ends)."""
    if len(at_ns) == 0 or len(t_ns) == 0:
        return t_ns[:0]
    i0 = max(int(np.searchsorted(t_ns, at_ns[0], side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(t_ns, at_ns[-1], side="right")), len(t_ns) - 1)
    return t_ns[i0:i1 + 1]


def find_gaps(t_ns: np.ndarray, what: str, *, interpolated: bool, first_ns: int | None = None,
              factor: float = GAP_FACTOR) -> list[Gap]:
    """The steps of ``t_ns`` longer than ``factor`` times its median step (none below 3 stamps)."""
    if factor <= 1:
        raise InvalidParameter("factor", f"must be > 1, got {factor}")
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if len(t_ns) < 3:
        return []
    dt = np.diff(t_ns)
    med = float(np.median(dt))
    first = int(t_ns[0]) if first_ns is None else int(first_ns)
    return [Gap(what, int(t_ns[i]), int(t_ns[i + 1]), med, interpolated, first)
            for i in np.flatnonzero(dt > factor * med)]


def holes_in(gaps: Sequence[Gap], window: tuple[float | None, float | None], factor: float = GAP_FACTOR
             ) -> list[Gap]:
    """The gaps of a timing stream that leave a hole in ``window`` (ns, None: open): whose part
    inside it is itself longer than ``factor`` median steps (a window that starts or ends inside
    a gap sees only that part of it; a gap wholly inside, all of it)."""
    lo = -np.inf if window[0] is None else window[0]
    hi = np.inf if window[1] is None else window[1]
    return [g for g in gaps if min(g.end_ns, hi) - max(g.start_ns, lo) > factor * g.median_ns]


def accept_gaps(gaps: Sequence[Gap], max_gap: float | None, source: str, t0_ns: int | None = None,
                scope: str = "in the samples used") -> tuple[Gap, ...]:
    """The gaps, when ``max_gap`` (s; None: none) accepts every one; else ``BadInput`` listing
    those it does not (start, end and length, in s from ``t0_ns``, else from each stream's first
    stamp)."""
    if max_gap is not None and not max_gap > 0:
        raise InvalidParameter("max_gap", f"must be > 0 s, got {max_gap}")
    refused = [g for g in gaps if max_gap is None or g.length_s > max_gap]
    if not refused:
        return tuple(gaps)
    listed = "; ".join(g.describe(t0_ns) for g in refused[:5])
    more = f"; and {len(refused) - 5} more" if len(refused) > 5 else ""
    origin = " (from its first stamp)" if t0_ns is None else ""
    rule = (f"longer than max_gap = {max_gap:g} s" if max_gap is not None else
            f"steps longer than {GAP_FACTOR:g} x the stream's median step of {refused[0].median_ns / 1e6:.3g} ms; "
            "max_gap (s) accepts gaps up to that length")
    raise BadInput(f"{source}: {len(refused)} gap(s) {scope}: {listed}{more}{origin} ({rule})")


def gap_notes(gaps: Sequence[Gap], max_gap: float | None, t0_ns: int | None) -> tuple[str, ...]:
    """The accepted gaps as lines for a result's warnings: those interpolated across, and those of
    the timing stream (no poses there; the fit uses the poses either side)."""
    limit = f"max_gap = {max_gap:g} s" if max_gap is not None else "max_gap"
    notes = []
    across = [g for g in gaps if g.interpolated]
    holes = [g for g in gaps if not g.interpolated]
    if across:
        notes.append(f"{limit}: interpolated across {len(across)} gap(s): " + "; ".join(g.describe(t0_ns) for g in across))
    if holes:
        notes.append(f"{limit}: accepted {len(holes)} gap(s) without poses (the fit uses the poses either side): "
                     + "; ".join(g.describe(t0_ns) for g in holes))
    return tuple(notes)


def resample(track: PoseTrack, t_ns: np.ndarray) -> PoseTrack:
    """``track`` at the stamps ``t_ns`` (linear positions, slerp rotations; constant if it has
    one sample); stamps outside its span are refused (``BadInput``)."""
    from scipy.spatial.transform import Slerp

    t_ns = np.asarray(t_ns, dtype=np.int64)
    if len(track) == 1:
        return PoseTrack(track.parent, track.child, t_ns, np.tile(track.position, (len(t_ns), 1)),
                         track.rotation[np.zeros(len(t_ns), dtype=int)], track.source, track.gaps)
    if t_ns.size and (t_ns[0] < track.t_ns[0] or t_ns[-1] > track.t_ns[-1]):
        raise BadInput(f"{track.source}: transform {track.parent} -> {track.child} covers {_span(track.t_ns)}, "
                       f"needed over {_span(t_ns)}")
    ts, tq = (track.t_ns - track.t_ns[0]) / 1e9, (t_ns - track.t_ns[0]) / 1e9
    pos = np.column_stack([np.interp(tq, ts, track.position[:, k]) for k in range(3)])
    return PoseTrack(track.parent, track.child, t_ns, pos, Slerp(ts, track.rotation)(tq), track.source, track.gaps)


def compose(outer: PoseTrack, inner: PoseTrack) -> PoseTrack:
    """``inner`` (child in frame F) expressed in ``outer``'s parent (``outer``: F in that
    parent), on ``inner``'s stamps; the accepted gaps of both travel with it."""
    if outer.child != inner.parent:
        raise InvalidParameter("inner", f"starts at frame {inner.parent!r}, outer ends at {outer.child!r}")
    o = resample(outer, inner.t_ns)
    return PoseTrack(outer.parent, inner.child, inner.t_ns, o.position + o.rotation.apply(inner.position),
                     o.rotation * inner.rotation, inner.source, inner.gaps + outer.gaps)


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


def _scope(window: Window | None, t_ns: np.ndarray, t0_ns: int | None) -> str:
    """Where gaps were looked for, for messages: the window (its open sides, and no window, the
    track's own edges) on the log's time base, when that is known."""
    if t0_ns is None or not len(t_ns):
        return "in the samples used"
    t = (np.asarray(t_ns, dtype=np.int64) - int(t0_ns)) / 1e9
    window = window or (None, None)
    lo = t[0] if window[0] is None else window[0]
    hi = t[-1] if window[1] is None else window[1]
    return f"in the estimation window {lo:.3f}:{hi:.3f} s"


def _samples(n: int) -> str:
    return "one sample" if n == 1 else f"{n} samples"


def _span(t_ns: np.ndarray, t0_ns: int | None = None) -> str:
    origin = int(t0_ns or 0)
    return f"[{(t_ns[0] - origin) / 1e9:.3f}, {(t_ns[-1] - origin) / 1e9:.3f}] s"
