"""The planner's vectorised kernels against their plain forms: the same numbers, bit for bit.

The fast forms share trigonometry (``pose_checks``), draw and sum the Monte-Carlo errors in
place (``perturbed``), check validity alone (``pose_valid``, ``success_rate``) and join
connected runs by union-find (``region_of``) and take the summary's median without ``np.median``
(``planner._median``); each is compared here with the composition of the public functions or
the plain formula it replaced.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from mrrtool.planning.check import CHOOSE, REPORT, monte_carlo, perturbed, success_rate
from mrrtool.planning.constraints import CHUNK, obstacle_clearance, pose_checks, pose_valid
from mrrtool.planning.geometry import DoorGeometry, door_state, pose_for_door
from mrrtool.planning.grid import region_of
from mrrtool.planning.planner import _median


def _geom(wall=False):
    th = math.asin(0.15 / 0.35)
    return DoorGeometry(radius=0.84, side=1, theta2d=th, forearm=0.35 * math.cos(th) + 0.35, wrist=0.15,
                        mount_xy=(0.30, 0.0), footprint=(0.9, 0.65), door_width=0.9,
                        q1_limits=(-math.pi, math.pi), q4_limits=(-0.5236, 0.5236), wall=wall)


def _scattered_poses(g, n, seed=5):
    rng = np.random.default_rng(seed)
    pose = pose_for_door(rng.uniform(0.0, 1.6, n), rng.uniform(-2.0, 2.0, n), rng.uniform(-0.8, 0.8, n), g)
    return pose + rng.normal(scale=[0.15, 0.15, 0.3], size=(n, 3))


@pytest.mark.parametrize("wall", [False, True])
def test_pose_checks_are_the_door_state_and_the_clearance(wall):
    """One pass computes the yaw's and the door angle's sines and cosines once; the results are
    those of ``door_state`` and ``obstacle_clearance`` (at door angle 0 where out of reach)."""
    g = _geom(wall)
    pose = _scattered_poses(g, CHUNK + 1904)  # two chunks
    chk = pose_checks(pose.reshape(30, 200, 3), g)
    st = door_state(pose, g)
    assert 0.2 < st["reach"].mean() < 1.0
    for key in ("phi", "q1", "q4", "reach"):
        np.testing.assert_array_equal(chk[key].ravel(), st[key])
    np.testing.assert_array_equal(chk["clearance"].ravel(), obstacle_clearance(pose, np.nan_to_num(st["phi"]), g))
    lo4, hi4 = g.q4_limits
    want = st["reach"] & (np.minimum(st["q4"] - lo4, hi4 - st["q4"]) >= 0) & (chk["clearance"].ravel() > 0)
    want &= np.minimum(st["q1"] - g.q1_limits[0], g.q1_limits[1] - st["q1"]) >= 0
    np.testing.assert_array_equal(chk["valid"].ravel(), want)
    assert 0.05 < want.mean() < 0.95
    np.testing.assert_array_equal(pose_valid(pose, g), want)


def _perturbed_plain(pose, t, error, runs, seed, heading, stream):
    """The error model of ``perturbed`` as first written: a (runs, dims, 3, N) sum, offsets added to copies."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream,)))
    tau = (t - t[0]) / max(float(t[-1] - t[0]), 1e-9)

    def smooth(n_runs, dims):
        f = rng.uniform(0.5, 3.0, size=(n_runs, dims, 3))
        ph = rng.uniform(0, 2 * np.pi, size=(n_runs, dims, 3))
        a = rng.normal(size=(n_runs, dims, 3))
        arg = (2 * np.pi * f[..., None]).astype(np.float32) * tau.astype(np.float32) + ph[..., None].astype(np.float32)
        return np.moveaxis(np.sum(a[..., None] * np.sin(arg), axis=2, dtype=np.float64), 1, 2)

    fade = 1 - np.exp(-tau / 0.1)
    dp = smooth(runs, 2) * fade[None, :, None]
    dp *= error / np.maximum(np.max(np.hypot(dp[..., 0], dp[..., 1]), axis=1), 1e-12)[:, None, None]
    dy = smooth(runs, 1)[..., 0] * fade[None]
    dy *= (math.atan(error) if heading else 0.0) / np.maximum(np.max(np.abs(dy), axis=1), 1e-12)[:, None]
    pert = pose[None].repeat(runs, axis=0)
    pert[..., :2] += dp
    pert[..., 2] += dy
    return pert


@pytest.mark.parametrize(("error", "runs", "seed", "heading", "stream"),
                         [(0.10, 40, 0, True, REPORT), (0.12, 7, 3, True, CHOOSE), (0.02, 5, 9, False, REPORT)])
def test_perturbed_draws_the_same_runs_as_the_plain_form(error, runs, seed, heading, stream):
    g = _geom()
    pose = pose_for_door(np.linspace(0.05, 1.5, 301), -1.0, 0.1, g)
    t = np.linspace(0.0, 7.3, 301)
    got = perturbed(pose, t, error, runs, seed, heading, stream)
    np.testing.assert_array_equal(got, _perturbed_plain(pose, t, error, runs, seed, heading, stream))
    offset = np.hypot(*(got[..., :2] - pose[..., :2]).transpose(2, 0, 1))
    np.testing.assert_allclose(offset.max(axis=1), error, rtol=1e-12)  # each run's largest offset is the amplitude


def test_success_rate_is_the_monte_carlo_share():
    g = _geom()
    pose = pose_for_door(np.linspace(0.05, 1.5, 300), -1.0, 0.1, g)
    t = np.linspace(0.0, 8.0, 300)
    for stream in (CHOOSE, REPORT):
        mc = monte_carlo(pose, t, g, 0.2, 60, 2, stream=stream)
        assert 0.0 < mc["success_rate"] < 1.0
        assert success_rate(pose, t, g, 0.2, 60, 2, stream=stream) == mc["success_rate"]


def test_region_follows_a_winding_corridor():
    """A corridor winding through the grid is one component however far it winds (union-find of
    runs); cut once, the far part is dropped."""
    mask = np.zeros((2, 41, 30), dtype=bool)
    mask[:, ::2] = True
    for r in range(1, 41, 2):
        mask[:, r, -1 if r % 4 == 1 else 0] = True  # the turns, alternately right and left
    mask[1, 21] = False  # slice 1: the corridor cut half-way
    seed = np.zeros_like(mask)
    seed[:, 0, 0] = True
    got = region_of(mask, seed)
    np.testing.assert_array_equal(got[0], mask[0])
    lab, _ = ndimage.label(mask[1])
    np.testing.assert_array_equal(got[1], lab == lab[0, 0])
    assert got[1].sum() == mask[1, :21].sum()


@pytest.mark.parametrize("n", [1, 2, 3, 4, 441, 442])
def test_median_is_numpys(n):
    rng = np.random.default_rng(n)
    for scale in (1e-300, 1.0, 1e300):
        x = rng.normal(size=n) * scale
        assert _median(x) == np.median(x)


def test_median_of_nothing_is_nan_as_numpys():
    with pytest.warns(RuntimeWarning):
        assert math.isnan(np.median(np.empty(0)))
    assert math.isnan(_median(np.empty(0)))
