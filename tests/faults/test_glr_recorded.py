"""The glr evaluation's detections are those recorded before its kernel was rewritten for speed.

The values below were recorded with the per-sample weighted least-squares refit and the
candidate-by-candidate slope scan; the rewritten kernel (queued fits solved side by side, the
candidates in one run, no reference counts) performs each fit's and each candidate's operations
in the same order, so the statistic is the same to the bit (the door-task sample's entries were
recorded again with the rewritten kernel when that sample was remade from the spatial door plant,
after the kernel had matched the old recordings on the old sample). Asserted here: every alarm episode's start (to 1 µs, i.e.
the same sample), the fault type named, the peak statistic (to 1e-12 relative), and, on the
first runs of the README's detector study, delay, false alarms and isolation.
"""

import numpy as np
import pytest

import mrrtool
from mrrtool.experiments.detector_study import evaluate_detector
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.thresholds import alarm_episodes

# (sample, --theta0-pct): joint -> (alarm episode starts s, isolated fault type, peak statistic)
EXPECTED = {
    ('door-task.csv.gz', 0): {  # re-recorded with the kernel above when the door plant became spatial
        'j1': ((5.56, 5.9, 17.28, 27.18, 28.14), 'ramp', 3.030521987794357),
        'j2': ((4.06,), 'ramp', 5.437808427515125),
        'j3': ((), None, 0.9129570019101994),
        'j4': ((2.24, 2.46, 35.6, 36.8), 'ramp', 2.0608582108189446),
        'j5': ((4.28,), 'ramp', 2.615453274268808),
    },
    ('door-task.csv.gz', 30): {
        'j1': ((2.12, 17.1, 27.7), 'ramp', 6.817904347201827),
        'j2': ((2.18, 4.08), 'ramp', 5.210929244444009),
        'j3': ((), None, 0.8477221680143814),
        'j4': ((2.26, 2.46, 4.2, 36.8), 'ramp', 1.9604039352112732),
        'j5': ((4.26,), 'ramp', 2.735506036581161),
    },
    ('fault-free-swinging.csv.gz', 0): {
        'j1': ((9.504, 9.644), 'free-swinging', 67.97194309883949),
        'j2': ((), None, 0.09720097481541679),
    },
    ('fault-free-swinging.csv.gz', 30): {
        'j1': ((9.504, 9.644), 'free-swinging', 65.17076567122879),
        'j2': ((), None, 0.09083872463923423),
    },
    ('fault-free.csv.gz', 0): {
        'j1': ((), None, 0.10216563836276697),
        'j2': ((), None, 0.10475079276748316),
    },
    ('fault-free.csv.gz', 30): {
        'j1': ((), None, 0.10764445282400947),
        'j2': ((), None, 0.08762663861455774),
    },
    ('fault-ramp.csv.gz', 0): {
        'j1': ((), None, 0.11599641772971796),
        'j2': ((9.518,), 'ramp', 1168.5768012480391),
    },
    ('fault-ramp.csv.gz', 30): {
        'j1': ((), None, 0.10701428253161253),
        'j2': ((9.518,), 'ramp', 1147.992413954834),
    },
    ('fault-saturated.csv.gz', 0): {
        'j1': ((9.502,), 'saturated', 1250.1430968951381),
        'j2': ((), None, 0.1355719737389089),
    },
    ('fault-saturated.csv.gz', 30): {
        'j1': ((9.502,), 'saturated', 1250.075458019477),
        'j2': ((), None, 0.1510657542822651),
    },
    ('friction-sweep.csv.gz', 0): {
        'j1': ((), None, 0.700850862529114),
        'j2': ((), None, 0.48917092139407237),
    },
    ('friction-sweep.csv.gz', 30): {
        'j1': ((5.851, 5.853, 5.914, 5.919, 6.159, 6.161, 6.163, 6.165, 6.168, 6.451, 6.453, 6.457, 6.764, 6.767,
                6.769, 7.119, 7.154, 7.411, 7.414, 7.463), 'unknown', 3.3599747626698613),
        'j2': ((5.842, 5.844, 6.147, 6.149, 6.813, 6.815, 6.83, 7.06, 7.368), 'unknown', 6.238976805856185),
    },
    ('passive-test.csv.gz', 0): {
        'j1': ((6.867,), 'unknown', 1.0879531465225207),
        'j2': ((), None, 0.0),
    },
    ('passive-test.csv.gz', 30): {
        'j1': ((), None, 0.8164308037831979),
        'j2': ((), None, 0.0),
    },
}


@pytest.mark.parametrize("name,pct", sorted(EXPECTED))
def test_glr_detections_on_the_samples_are_the_recorded_ones(name, pct):
    log = mrrtool.read_log(mrrtool.samples_dir() / name)
    det = mrrtool.detect_faults(log, theta0_pct=pct)
    assert det.threshold.method == "glr"
    assert {j.name for j in det.joints} == set(EXPECTED[name, pct])
    for j in det.joints:
        starts, fault_type, peak = EXPECTED[name, pct][j.name]
        np.testing.assert_allclose(log.t[alarm_episodes(j.alarm)], starts, rtol=0, atol=1e-6, err_msg=j.name)
        assert (j.isolation.fault_type if j.isolation else None) == fault_type, j.name
        assert j.peak_stat == pytest.approx(peak, rel=1e-12, abs=1e-300), j.name


# the first runs of `mrrtool evaluate-detector --seed 4711 --method glr --estimator momentum`
STUDY = [  # (fault, delay ms, isolated as); no false alarm in any
    ("free-swinging", 3.649619, "free-swinging"),
    ("free-swinging", 5.974696, "free-swinging"),
    ("free-swinging", 2.578517, "free-swinging"),
    ("ramp", 57.028704, "ramp"),
]


def test_glr_detections_in_the_detector_study_are_the_recorded_ones():
    ev = evaluate_detector(len(STUDY), seed=4711, methods=("glr",), estimators=(EstimatorSettings(estimator="momentum"),))
    for run, (fault, delay, iso) in zip(ev.runs, STUDY):
        assert run["run"]["fault"] == fault
        for label in ("glr", "momentum/glr"):
            got = run["methods"][label]
            assert got["false_alarms"] == 0, label
            assert got["delay_ms"] == pytest.approx(delay, abs=1e-6), label
            assert got["isolated_as"] == iso, label


def _scan_reference(test, zs, restarts):
    """The slope statistic as it was computed before: a ring of candidates, each updated and
    compared in turn (``if g > best``, so a nan candidate is skipped)."""
    slots, stride = test.glr_slots, test.glr_stride
    s, n = [0.0] * slots, [-1] * slots
    out = []
    for k, (z, restart) in enumerate(zip(zs, restarts)):
        if restart:
            n = [-1] * slots
            out.append(0.0)
            continue
        if k % stride == 0:
            c = (k // stride) % slots
            s[c], n[c] = 0.0, 0
        best = 0.0
        for c in range(slots):
            if n[c] < 0:
                continue
            n[c] += 1
            s[c] += n[c] * z
            g = s[c] * s[c] * (3.0 / (n[c] * (n[c] + 1.0) * (2.0 * n[c] + 1.0)))
            if g > best:
                best = g
        out.append(best)
    return out


def test_slope_scan_is_the_candidate_by_candidate_one_to_the_bit_nan_and_restarts_included():
    from mrrtool.faults.steps import glr_layout, residual_buffers, slope_glr
    from mrrtool.faults.thresholds import ThresholdSpec, residual_test

    test = residual_test(ThresholdSpec(method="glr", glr_window=0.1, glr_stride=0.003), 1e-3, 1.0, 10.0,
                         np.zeros(4), None)
    rng = np.random.default_rng(5)
    zs = rng.normal(size=900) + np.linspace(0, 3, 900)
    zs[[30, 400]] = np.nan  # the candidates alive then turn nan; later ones are clean
    restarts = np.zeros(900, dtype=bool)
    restarts[[200, 201, 650]] = True
    buf = residual_buffers(test)
    state = (buf.glr, buf.glr_i, buf.glr_bits, glr_layout(test.glr_slots, test.glr_stride, test.glr_delay))
    got = [slope_glr(test, *state, k, z, r) for k, (z, r) in enumerate(zip(zs, restarts))]
    want = _scan_reference(test, zs, restarts)
    assert got == want  # exact: the same operations in the same order
    assert max(want) > 10 and want[33] > 0  # the slope is found; a nan does not hide the candidates after it (33: one)


def _own_body(ir: str, name: str) -> str:
    """The LLVM definition of the function whose mangled name contains ``name`` (not its wrappers)."""
    import re

    for m in re.finditer(r"define [^@]*@\"?([^\"(]+)\"?\((.*?)\n}\n", ir, re.S):
        if m.group(1).startswith("_ZN") and name in m.group(1):
            return m.group(0)
    raise AssertionError(f"no definition of {name}")


@pytest.mark.slow  # compiles the glr step afresh (about 5 s)
def test_the_glr_step_takes_no_reference_counts_and_solves_its_fits_vectorised():
    """What made the glr 6x the cusum: an atomic reference count per array at each call of its step
    (its loops and branches keep numba from pairing them), and fits solved one lane at a time.
    Compiled afresh here (a kernel loaded from the cache cannot be inspected)."""
    import platform

    from numba import njit

    from mrrtool.faults import steps
    from mrrtool.faults.thresholds import ThresholdSpec, residual_test

    test = residual_test(ThresholdSpec(method="glr"), 1e-3, 1.0, 10.0, np.array([0.5, 0.1, 0.3, 0.1]), None)
    buf = steps.residual_buffers(test)
    stat = njit(nogil=True)(steps.glr_drift_stat.py_func)
    stat(test, buf.glr, buf.glr_i, buf.glr_bits, buf.glr_fit, 0, 0.1, (0.1, 0.2, 0.3, 0.4), False, 1.0)
    body = _own_body(stat.inspect_llvm(stat.signatures[0]), "glr_drift_stat")
    assert "NRT_incref" not in body and "NRT_decref" not in body
    if platform.machine() in ("x86_64", "AMD64"):
        fit = njit(nogil=True, error_model="numpy")(steps.fit_pending.py_func)
        fit(buf.glr, buf.glr_i, buf.glr_fit, steps.glr_layout(test.glr_slots, test.glr_stride, test.glr_delay))
        assert "vsqrtpd" in fit.inspect_asm(fit.signatures[0])  # packed square roots: the lanes side by side
