"""Each compiled kernel is compiled once for all the ways mrrtool calls it.

numba compiles a kernel again for every new mix of argument types — a read-only array (a log's) is
another type than a writable one, a strided column another than a contiguous array, int64 another
than float64 — and each version costs its compile time on a fresh machine, in every command that
meets it first. These tests run the common paths (a simulation from a scenario and from a replay,
the open-loop replay, the per-sample controller, detection on a CSV, an MCAP and a one-joint log,
with the distributed and the centralized estimator) and count each kernel's compiled versions.
"""

import numpy as np
import pytest
from numba.core import compiler, typed_passes, types
from numba.core.registry import cpu_target

import mrrtool
from mrrtool import JointLog, load_robot, read_log


def callee_signatures(caller, callee) -> set:
    """The argument types with which ``caller`` (a kernel run in this process, once) calls the
    kernel ``callee``, from a fresh type inference: a kernel loaded from the cache keeps no types of
    its callees, and their own dispatchers only know the versions compiled in this process."""
    (args,) = caller.signatures
    typing = cpu_target.typing_context
    typing.refresh()
    typemap, _, calltypes, _ = typed_passes.type_inference_stage(
        typing, cpu_target.target_context, compiler.run_frontend(caller.py_func), args, None)
    found = {sig.args for expr, sig in calltypes.items()
             if getattr(expr, "op", None) == "call" and isinstance(typemap[expr.func.name], types.Dispatcher)
             and typemap[expr.func.name].dispatcher is callee}
    assert found, f"{caller.py_func.__name__} does not call {callee.py_func.__name__}"
    return found


@pytest.fixture(scope="module")
def robot():
    return load_robot("mrr-2link")


def test_the_simulator_and_the_controller_are_compiled_once(robot):
    from mrrtool import control_kernels
    from mrrtool.control import DistributedController, controller_arrays, run_controller
    from mrrtool.replay import replay_closed_loop, replay_open_loop
    from mrrtool.sim import kernel
    from mrrtool.sim.scenarios import fault_experiment

    log = fault_experiment(duration=0.2, noise="none")  # the scenario's own (writable) arrays
    replay_closed_loop(log, robot, noise="none")  # the log's read-only arrays, resimulated
    replay_open_loop(log, robot)  # the log's arrays, read-only
    n = log.n_samples
    P, TH, THK = controller_arrays(robot)
    zeros = np.zeros((n, 2))
    run_controller(P, TH, THK, log.t.copy(), np.ones((n, 2), int), zeros, zeros, zeros, zeros, zeros, zeros + 1)
    DistributedController(robot).step(0.0, log.q[0], log.dq[0], log.tau_s[0], log.q_des[0], mode=[1, 1])

    assert len(kernel.simulate_kernel.signatures) == 1, kernel.simulate_kernel.signatures
    assert len(control_kernels._run_controller.signatures) == 1, control_kernels._run_controller.signatures
    step = control_kernels.controller_step
    used = (callee_signatures(kernel.simulate_kernel, step) | callee_signatures(control_kernels._run_controller, step)
            | set(step.signatures))
    assert len(used) == 1, used


def test_the_detector_pass_is_compiled_once(robot, tmp_path):
    from mrrtool.faults.detector import detect
    from mrrtool.faults.estimator import EstimatorSettings
    from mrrtool.faults.joint_pass import _build
    from mrrtool.faults.steps import GLR
    from mrrtool.io import write_log

    csv = read_log(mrrtool.samples_dir() / "fault-ramp.csv.gz")
    write_log(csv, tmp_path / "run.mcap")
    mcap = read_log(tmp_path / "run.mcap")
    one = JointLog(t=csv.t, joint_names=("j1",), **{s: getattr(csv, s)[:, :1] for s in ("q", "dq", "tau_cmd", "tau_s")})
    assert one.dq[:, 0].flags.c_contiguous and not csv.dq[:, 0].flags.c_contiguous  # both layouts of a column
    found = [detect(csv, robot), detect(mcap, robot), detect(one, robot),
             detect(csv, robot, estimator=EstimatorSettings(estimator="centralized"))]
    assert found[0].to_dict()["joints"] == found[1].to_dict()["joints"]
    # the sample's ramp is on j2 (at 9.5 s): found by each estimator, from the CSV and the MCAP alike
    assert [[j.first_alarm_s is not None for j in d.joints] for d in found] == [[False, True], [False, True], [False],
                                                                                [False, True]]
    assert len(_build(GLR).signatures) == 1, _build(GLR).signatures


def test_the_filters_and_the_regression_are_compiled_once(robot):
    from mrrtool.faults import estimator, steps
    from mrrtool.faults.filters import lowpass

    log = read_log(mrrtool.samples_dir() / "fault-free.csv.gz").window(0.0, 2.0)
    column, fresh = log.tau_cmd[:, 1], np.sin(log.t)
    np.testing.assert_array_equal(lowpass(column, 1.0, 10.0, 1e-3), lowpass(column.copy(), 1.0, 10.0, 1e-3))
    lowpass(np.column_stack([fresh, fresh]), 1.0, 10.0, 1e-3)
    lowpass(list(fresh[:10]), 1.0, 10.0, 1e-3)
    joint, settings = robot.joints[1], estimator.EstimatorSettings()
    signals = [(log.dq[:, 1], log.tau_cmd[:, 1], log.tau_s[:, 1]), (fresh, fresh, np.zeros_like(fresh))]
    for dq, tau_cmd, tau_s in signals:
        estimator.joint_regression(dq, tau_cmd, tau_s, joint, joint.friction, settings, 1e-3)
        estimator.friction_sign(dq, tau_cmd, tau_s, joint, joint.friction, settings.stick_velocity)
    for kernel in (steps.filter_columns, estimator._regression_loop, estimator._sign_loop):
        assert len(kernel.signatures) == 1, (kernel.py_func.__name__, kernel.signatures)
