"""Shared simulator runs for the fault-detection tests (each simulated once per session)."""

import functools

import pytest

from mrrtool import load_robot


@functools.cache
def sim(fault=None, joint="j1", noise="none", seed=0, duration=None, pulses=True, fault_time=29.0, ramp_origin="fault"):
    from mrrtool.sim.scenarios import fault_experiment

    if duration is None:
        duration = 30.0 if fault is None else fault_time + 0.25
    return fault_experiment(fault=fault, fault_joint=joint, noise=noise, seed=seed, duration=duration,
                            pulses=pulses, fault_time=fault_time, ramp_origin=ramp_origin)


@pytest.fixture(scope="session")
def robot():
    return load_robot("mrr-2link")


@pytest.fixture(scope="session")
def simlog():
    return sim


def until_idle(items) -> list:
    """What a follower yields until it first reports ``Idle`` (everything there is so far)."""
    from mrrtool.io.follow import Idle

    out = []
    for item in items:
        if isinstance(item, Idle):
            return out
        out.append(item)
    return out
