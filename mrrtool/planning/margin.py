"""The safe margin of base positions per door angle (thesis sec. 4.5.3, Fig. 4.5)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .constraints import obstacle_clearance
from .geometry import DoorGeometry, canonical_geometry, door_state, j4_position, pose_for_door
from .grid import distance_to_false, region_of


@dataclass(frozen=True, eq=False)
class SafeMargin:
    """The margin of allowed base positions per door angle (thesis Fig. 4.5), canonical side.

    Slice k (door angle ``phi[k]``) is a grid in a frame attached to J4(phi): origin J4,
    axis ``e_n`` = the leaf's inward normal (towards the robot), ``e_t`` = the leaf direction;
    cell (i, j) is the base centre at J4 + t[i] e_t + n[j] e_n, with the base heading on the
    branch nearest the nominal heading. ``valid[k, i, j]``: reachable within the joint limits
    and no collision, kept only if connected to the nominal point (the thesis's stepping "until
    a check fails"). ``depth`` is each valid cell's distance to the nearest invalid one, m
    (computed on first use; ``depth_at`` finds it for the cells it is asked about alone).
    """

    phi: np.ndarray
    t: np.ndarray
    n: np.ndarray
    valid: np.ndarray
    resolution: float

    @cached_property
    def depth(self) -> np.ndarray:
        """(K, T, N) each valid cell's distance to the nearest invalid cell of its slice, m (0 on
        invalid cells; inf in a slice without one)."""
        return distance_to_false(self.valid) * self.resolution

    def cell_centres(self, k: int, geom: DoorGeometry) -> np.ndarray:
        """(len(t), len(n), 2) base positions of slice k in {G} (canonical side)."""
        j4, et, en = _j4_frame(self.phi[k], geom)
        return j4 + self.t[:, None, None] * et + self.n[None, :, None] * en

    def depth_at(self, phi: np.ndarray, xy: np.ndarray, geom: DoorGeometry) -> np.ndarray:
        """Margin depth (m) at base positions xy (M, 2) for door angles phi (M,); <0 outside."""
        phi = np.asarray(phi, dtype=float)
        step = max(self.phi[1] - self.phi[0], 1e-12) if len(self.phi) > 1 else 1.0
        k = np.clip(np.rint(np.nan_to_num((phi - self.phi[0]) / step)).astype(int), 0, len(self.phi) - 1)
        j4, et, en = _j4_frame(self.phi[k], geom)
        d = np.asarray(xy) - j4
        tt = np.einsum("...i,...i->...", d, et)
        nn = np.einsum("...i,...i->...", d, en)
        i = np.rint((tt - self.t[0]) / self.resolution).astype(int)
        j = np.rint((nn - self.n[0]) / self.resolution).astype(int)
        inside = (i >= 0) & (i < len(self.t)) & (j >= 0) & (j < len(self.n)) & np.isfinite(phi)
        out = np.full(len(phi), -1.0)
        hit = np.flatnonzero(inside)
        hit = hit[self.valid[k[hit], i[hit], j[hit]]]
        for kk in set(k[hit].tolist()):  # per slice: the nearest invalid cell, by brute force
            sel = hit[k[hit] == kk]
            fi, fj = np.nonzero(_invalid_border(self.valid[kk]))  # the only candidates
            if fi.size == 0:
                out[sel] = np.inf
                continue
            d2 = (i[sel, None] - fi[None]) ** 2 + (j[sel, None] - fj[None]) ** 2
            out[sel] = np.sqrt(d2.min(axis=1)) * self.resolution
        return out


def _invalid_border(valid: np.ndarray) -> np.ndarray:
    """The invalid cells of a slice (T, N) with a valid 4-neighbour.

    The invalid cell nearest a valid one is among them: its neighbour one step towards the valid
    cell is nearer to it, so that neighbour is valid.
    """
    near = np.zeros_like(valid)
    near[1:] |= valid[:-1]
    near[:-1] |= valid[1:]
    near[:, 1:] |= valid[:, :-1]
    near[:, :-1] |= valid[:, 1:]
    return near & ~valid


def _j4_frame(phi, geom: DoorGeometry):
    phi = np.asarray(phi, dtype=float)
    j4 = j4_position(phi, canonical_geometry(geom))
    et = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    en = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
    return j4, et, en


def margin_angles(phi_from: float, phi_to: float, resolution_deg: float) -> np.ndarray:
    """Door angles of the margin slices: from ``phi_from`` to ``phi_to`` in steps <= resolution."""
    n_ang = max(int(math.ceil(abs(phi_to - phi_from) / math.radians(resolution_deg) - 1e-9)) + 1, 2)
    return np.linspace(phi_from, phi_to, n_ang)


def safe_margin(geom: DoorGeometry, phi_from: float, phi_to: float, nominal_q1=0.0,
                resolution_deg: float = 1.0, resolution_m: float = 0.01) -> SafeMargin:
    """Safe-margin algorithm of sec. 4.5.3 (Fig. 4.5), vectorised over angles and cells.

    For each door angle (step ``resolution_deg``) and each base position on a grid of
    ``resolution_m`` around J4: the heading is solved from the grasp triangle (the branch
    nearest the nominal heading, q1 = ``nominal_q1``, q4 = 0), then arm IK within the joint
    limits and footprint-vs-leaf collision are checked. Canonical side (s = +1).
    """
    g = canonical_geometry(geom)
    phi = margin_angles(phi_from, phi_to, resolution_deg)
    L, (mx, my) = g.forearm, g.mount_xy
    m = math.hypot(mx, my)
    lo4, hi4 = g.q4_limits
    # J1 lies on an arc of radius L about J4 within the q4 limits; base centre within m of J1
    fore = -math.pi / 2 + g.grasp_yaw - np.linspace(lo4, hi4, 61)  # forearm direction at phi = 0
    arc_t = -L * np.cos(fore)  # J1 - J4 = -L u(fore), in (e_t, e_n) = the axes at phi = 0
    arc_n = -L * np.sin(fore)
    pad = m + 2 * resolution_m
    t = np.arange(arc_t.min() - pad, arc_t.max() + pad + resolution_m / 2, resolution_m)
    n = np.arange(arc_n.min() - pad, arc_n.max() + pad + resolution_m / 2, resolution_m)
    j4, et, en = _j4_frame(phi, g)
    # Reach and joint angles are invariant in the J4-attached frame (the whole triangle turns
    # with the leaf), so they are solved once on the grid of slice 0 and turned by phi_k; so is
    # the footprint's clearance to the leaf (J4 is fixed to the leaf), so only the branch picked
    # (and the wall, with ``wall``) is per slice.
    tt, nn = np.meshgrid(t, n, indexing="ij")
    D = -np.stack([tt, nn], axis=-1)  # J4 - base in the J4 frame
    dn = np.hypot(D[..., 0], D[..., 1])
    # heading from |base + R(yaw) m - J4| = L: cos(yaw + mu - angle(D)) = (m^2 + |D|^2 - L^2) / (2 m |D|)
    cosb = (m * m + dn * dn - L * L) / (2 * m * np.maximum(dn, 1e-12))
    ok = np.abs(cosb) <= 1
    beta = np.arccos(np.clip(cosb, -1, 1))
    mu = math.atan2(my, mx)
    base_ang = np.arctan2(D[..., 1], D[..., 0]) - mu
    cand = np.stack([base_ang + beta, base_ang - beta])  # the two heading branches
    j40 = j4_position(0.0, g)
    lo1, hi1 = g.q1_limits
    branch_ok = []
    for yb in cand:
        st = door_state(np.stack([j40[0] + tt, j40[1] + nn, yb], axis=-1), g)
        q1b, q4b = np.nan_to_num(st["q1"], nan=9.0), np.nan_to_num(st["q4"], nan=9.0)
        branch_ok.append(ok & st["reach"] & (q4b >= lo4) & (q4b <= hi4) & (q1b >= lo1) & (q1b <= hi1))
    nominal = np.asarray(nominal_q1, dtype=float)
    if nominal.ndim == 2:  # nominal base poses per slice (canonical {G})
        nom = nominal
    else:
        nom = pose_for_door(phi, np.broadcast_to(nominal, phi.shape), 0.0, g)
    nom_yaw0 = nom[:, 2] - phi  # nominal heading in the J4 frame
    # per slice, the branch nearest the nominal heading, on the cells where either branch holds
    ci, cj = np.nonzero(branch_ok[0] | branch_ok[1])
    cc = cand[:, ci, cj]
    # nearer = larger cos(branch - nominal), expanded so that no (K, cells) angle is wrapped; a few
    # slices at a time (small temporaries)
    cn, sn, cb, sb = np.cos(nom_yaw0)[:, None], np.sin(nom_yaw0)[:, None], np.cos(cc), np.sin(cc)
    pick = np.empty((len(phi), ci.size), dtype=bool)  # (K, cells)
    for k in range(0, len(phi), 16):
        r = slice(k, k + 16)
        pick[r] = cn[r] * cb[1] + sn[r] * sb[1] > cn[r] * cb[0] + sn[r] * sb[0]
    held = [b[ci, cj] for b in branch_ok]
    valid = np.zeros((len(phi),) + tt.shape, dtype=bool)
    if g.wall:  # the wall does not turn with the leaf: every slice is checked on its own
        km, mm = np.nonzero(np.where(pick, held[1][None], held[0][None]))
        kk, ii, jj = km, ci[mm], cj[mm]
        c, s_ = np.cos(phi[kk]), np.sin(phi[kk])
        px = j4[kk, 0] + c * tt[ii, jj] - s_ * nn[ii, jj]
        py = j4[kk, 1] + s_ * tt[ii, jj] + c * nn[ii, jj]
        pose = np.stack([px, py, cc[pick[km, mm].astype(np.intp), mm] + phi[kk]], axis=-1)
        valid[kk, ii, jj] = obstacle_clearance(pose, phi[kk], g) > 0
    else:  # the leaf is fixed in the J4 frame: each cell's two branches are checked once, at slice 0
        pose0 = np.stack([np.broadcast_to(j40[0] + tt[ci, cj], cc.shape),
                          np.broadcast_to(j40[1] + nn[ci, cj], cc.shape), cc], axis=-1)
        clear = obstacle_clearance(pose0, np.zeros(cc.shape), g) > 0
        good = [h & ok for h, ok in zip(held, clear)]
        valid.reshape(len(phi), -1)[:, ci * tt.shape[1] + cj] = np.where(pick, good[1][None], good[0][None])
    # the thesis steps outward from the nominal position until a check fails: keep the
    # connected region containing the nominal point of each slice
    seed = np.zeros_like(valid)
    for k in range(len(phi)):
        d = nom[k, :2] - j4[k]
        i = int(round((d @ et[k] - t[0]) / resolution_m))
        j = int(round((d @ en[k] - n[0]) / resolution_m))
        if 0 <= i < len(t) and 0 <= j < len(n):
            seed[k, i, j] = True
    seeded = (seed & valid).any(axis=(1, 2))
    kept = np.where(seeded[:, None, None], region_of(valid, seed), valid)
    return SafeMargin(phi=phi, t=t, n=n, valid=kept, resolution=resolution_m)


def nominal_poses(phi_grid, phi_path, pose_path):
    """The path's pose at each margin slice (the first sample reaching that door angle)."""
    idx = np.searchsorted(np.maximum.accumulate(phi_path), phi_grid - 1e-9)
    return pose_path[np.clip(idx, 0, len(phi_path) - 1)]
