"""The glr evaluation's detections are those recorded before its kernel was rewritten for speed.

The values below were recorded with the per-sample weighted least-squares refit and the
candidate-by-candidate slope scan; the rewritten kernel (queued fits solved side by side, the
candidates in one run, no reference counts) performs each fit's and each candidate's operations
in the same order, so the statistic is the same to the bit (the door-task sample's entries were
recorded again with the rewritten kernel when that sample was remade from the spatial door plant,
after the kernel had matched the old recordings on the old sample). Asserted here: every alarm episode's start (to 1 µs, i.e.
the same sample), the fault type named, the peak statistic (to 1e-12 relative), and, on the
first runs of the README's detector study, delay, false alarms and isolation.

Every entry was recorded again when the front end came to take the command as held by the drive
while the joint moves (``steps.front_end_step``; docs/design.md, Detection on long logs) and the
slope threshold was calibrated again on that residual (glr_h 30 → 55). What changed: the door-task
sample (no fault: every alarm is false) loses j1's 17.28 s and 27.18 s episodes, j4's 36.8 s one,
and names j2's alarm ``saturated`` (was ``ramp``); the passive test's false j1 alarm at 6.867 s is
gone; the free-swinging sample's second j1 episode starts at 9.623 s (was 9.644 s), the ramp
sample's j2 alarm at 9.516 s (was 9.518 s); on the friction sweep from ±30 % (θ̂ far from the
friction, alarms throughout) j2 alarms also at 14.7–29.7 s. Peaks of the statistic fell by up to
49 % (up 36–39 % for the free-swinging j1, whose statistic is the CUSUM's). In the study, runs 2–4
are 4.97, 3.58 and 60.0 ms (were 3.97, 2.58 and 49.0).
"""

import platform

import numpy as np
import pytest

import mrrtool
from mrrtool.experiments.detector_study import evaluate_detector
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.thresholds import alarm_episodes

# (sample, --theta0-pct): joint -> (alarm episode starts s, isolated fault type, peak statistic)
EXPECTED = {
    ('door-task.csv.gz', 0): {
        'j1': ((5.56, 5.92, 28.3, 28.36), 'ramp', 1.6534330563007609),
        'j2': ((4.06,), 'saturated', 5.155227460746211),
        'j3': ((), None, 0.9126923939229987),
        'j4': ((2.24, 2.46, 35.6), 'ramp', 1.9479625094446642),
        'j5': ((4.28,), 'ramp', 2.615473143097307),
    },
    ('door-task.csv.gz', 30): {
        'j1': ((2.12, 17.24, 28.02), 'ramp', 3.972440762520408),
        'j2': ((2.2, 4.08), 'ramp', 5.025300032401977),
        'j3': ((), None, 0.8475606089859191),
        'j4': ((2.26, 2.46, 4.22, 35.6), 'ramp', 1.960404018610261),
        'j5': ((4.26,), 'ramp', 2.735514893002567),
    },
    ('fault-free-swinging.csv.gz', 0): {
        'j1': ((9.504, 9.623), 'free-swinging', 94.7729001646504),
        'j2': ((), None, 0.09226560138970796),
    },
    ('fault-free-swinging.csv.gz', 30): {
        'j1': ((9.504, 9.624), 'free-swinging', 88.95354499838969),
        'j2': ((), None, 0.08634648056173404),
    },
    ('fault-free.csv.gz', 0): {
        'j1': ((), None, 0.0949698865916472),
        'j2': ((), None, 0.09051235004668978),
    },
    ('fault-free.csv.gz', 30): {
        'j1': ((), None, 0.10283231335075786),
        'j2': ((), None, 0.07716535400286809),
    },
    ('fault-ramp.csv.gz', 0): {
        'j1': ((), None, 0.10652871552818355),
        'j2': ((9.516,), 'ramp', 651.7353604096959),
    },
    ('fault-ramp.csv.gz', 30): {
        'j1': ((), None, 0.09482619763106263),
        'j2': ((9.516,), 'ramp', 642.0774217929834),
    },
    ('fault-saturated.csv.gz', 0): {
        'j1': ((9.502,), 'saturated', 682.0319863324644),
        'j2': ((), None, 0.10479030353632575),
    },
    ('fault-saturated.csv.gz', 30): {
        'j1': ((9.502,), 'saturated', 682.0328295121492),
        'j2': ((), None, 0.1116002575776621),
    },
    ('friction-sweep.csv.gz', 0): {
        'j1': ((), None, 0.35953627948358935),
        'j2': ((), None, 0.4563389119556403),
    },
    ('friction-sweep.csv.gz', 30): {
        'j1': ((5.86, 5.862, 5.865, 6.174, 6.176, 6.179, 6.217, 6.458, 6.461, 6.771, 6.774, 7.15, 7.423, 7.433,
                7.459), 'unknown', 2.8163900710462144),
        'j2': ((5.846, 5.849, 6.15, 6.153, 7.063, 7.066, 7.37, 7.374, 14.657, 14.966, 22.159, 29.66), 'unknown',
               4.347756673461611),
    },
    ('passive-test.csv.gz', 0): {
        'j1': ((), None, 0.5934289890122841),
        'j2': ((), None, 0.0),
    },
    ('passive-test.csv.gz', 30): {
        'j1': ((), None, 0.44532589297265335),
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
    ("free-swinging", 4.974696, "free-swinging"),
    ("free-swinging", 3.578517, "free-swinging"),
    ("ramp", 60.028704, "ramp"),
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


@pytest.mark.slow  # compiles the fit solver afresh (a kernel loaded from the cache cannot be inspected)
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 instructions")
def test_the_glr_fits_are_solved_side_by_side():
    """The queued baseline fits are solved in packed SIMD lanes (``fit_pending``), not one by one.
    (That the glr call takes no reference counts: tests/faults/test_glr_kernel.py.)"""
    from numba import njit

    from mrrtool.faults import steps
    from mrrtool.faults.thresholds import ThresholdSpec, residual_test

    test = residual_test(ThresholdSpec(method="glr"), 1e-3, 1.0, 10.0, np.array([0.5, 0.1, 0.3, 0.1]), None)
    buf = steps.residual_buffers(test)
    fit = njit(nogil=True, error_model="numpy")(steps.fit_pending.py_func)
    fit(buf.glr, buf.glr_i, buf.glr_fit, steps.glr_layout(test.glr_slots, test.glr_stride, test.glr_delay))
    assert "vsqrtpd" in fit.inspect_asm(fit.signatures[0])  # packed square roots: the lanes side by side
