"""Table 3.1 from identified values: F_m per direction from a passive-test log's breakaways."""

import dataclasses
import json

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.io import write_log
from mrrtool.replay import THESIS_TABLE_3_1, identify_compensation, passive_analysis
from mrrtool.robot import load_robot
from mrrtool.sim.scenarios import passive_test

DIRECTIONS = ("positive", "negative")


def with_compensation(robot, joint, fm):
    joints = tuple(dataclasses.replace(j, passive_compensation=fm) if j.name == joint else j for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


@pytest.fixture(scope="module")
def mobile():
    return passive_analysis(passive_test(noise="realistic", seed=0))


def test_identified_f_m_matches_the_simulated_truth_per_direction(mobile):
    truth = (0.285, 0.303)  # mobile-mrr j1's passive_compensation, which the simulator ran with
    for d, fm in zip(DIRECTIONS, truth):
        row = mobile.identified[d]
        # 0.3 % of F_m: the two directions differ by 6 %, a swapped or one-sided estimate fails
        assert row["F_m"] == pytest.approx(fm, rel=3e-3)
        lo, hi = row["F_m_ci95"]
        assert lo < fm < hi and hi - lo < 0.01 * fm
        assert row["F_m_set"] == fm
    assert mobile.identified["method"] == "F_m = (a - b)/gamma, Eq. (3.6)-(3.7)"


def test_reduction_is_computed_from_the_identified_values(mobile):
    for d in DIRECTIONS:
        row, tab = mobile.identified[d], mobile.table[d]
        a = tab["without"]
        assert row["reduction"] == pytest.approx(row["F_m"] * 101 / a, rel=1e-12)
        assert row["reduction"] == pytest.approx(tab["reduction"], rel=1e-12)
        # Fc + Fs of j1, read high by the torque rise until the encoder shows motion (~0.4 %)
        assert row["breakaway_friction"] == pytest.approx(0.15 + 0.21, rel=6e-3)
        # the values set to match the thesis give its 79 % / 84 % to within half a point
        assert row["reduction"] == pytest.approx(THESIS_TABLE_3_1[d]["reduction"], abs=5e-3)
        lo, hi = row["reduction_ci95"]
        assert lo < row["reduction"] < hi and hi - lo < 0.01


def test_identification_follows_the_log_not_the_robot_file():
    """A run with another F_m, analysed with the built-in robot (F_m 0.285 / 0.303)."""
    sim = with_compensation(load_robot("mobile-mrr"), "j1", (0.20, 0.25))
    res = passive_analysis(passive_test(robot=sim, noise="realistic", seed=4), robot=load_robot("mobile-mrr"))
    for d, fm in zip(DIRECTIONS, (0.20, 0.25)):
        row = res.identified[d]
        assert row["F_m"] == pytest.approx(fm, rel=3e-3)
        assert row["F_m_ci95"][0] < fm < row["F_m_ci95"][1]
    # the reduction moves with F_m: (Fc + Fs − F_m)/(Fc + Fs) = 0.556 / 0.694 kept
    assert res.identified["positive"]["reduction"] == pytest.approx(0.20 / 0.36, abs=5e-3)
    assert res.identified["negative"]["reduction"] == pytest.approx(0.25 / 0.36, abs=5e-3)


def test_load_dependent_joint_uses_the_friction_load_term():
    """mrr-2link's j1 has g1 = 4.9: (a − b)/γ alone overestimates F_m by ~9 %."""
    log = passive_test(robot="mrr-2link", noise="realistic", seed=2)
    res = passive_analysis(log)
    fm = log.truth["compensation"]["j1"][0]
    for d in DIRECTIONS:
        row = res.identified[d]
        assert row["F_m"] == pytest.approx(fm, rel=0.02)
        assert row["F_m_ci95"][0] < fm < row["F_m_ci95"][1]
        assert row["compensation_link"] / 101 > 1.05 * fm  # the thesis's g_l = 1 reading would be wrong here
    assert "g_l" in res.identified["method"]


def test_missing_or_unmoved_push_leaves_a_direction_unidentified(mobile):
    pushes = [p for p in mobile.pushes if not (p.direction == -1 and p.compensation)]
    ident = identify_compensation(pushes, load_robot("mobile-mrr").joint("j1"))
    assert ident["positive"]["F_m"] is not None and ident["negative"]["F_m"] is None
    assert ident["negative"]["thesis_reduction"] == 0.84
    unmoved = [dataclasses.replace(p, moved=False) if p.compensation else p for p in mobile.pushes]
    assert all(identify_compensation(unmoved, None)[d]["reduction"] is None for d in DIRECTIONS)
    link_only = identify_compensation(mobile.pushes, None)
    assert link_only["positive"]["F_m"] is None and link_only["gear_ratio"] is None
    assert link_only["positive"]["compensation_link"] == pytest.approx(0.285 * 101, rel=3e-3)


def test_cli_reports_identified_f_m_and_thesis(tmp_path):
    path = tmp_path / "passive.csv"
    write_log(passive_test(noise="realistic", seed=1), path)
    before = path.read_bytes()
    r = CliRunner().invoke(cli, ["replay-controller", "passive", str(path)])
    assert r.exit_code == 0, r.output
    assert "F_m identified from the log" in r.stdout and "79 %" in r.stdout and "84 %" in r.stdout
    r = CliRunner().invoke(cli, ["replay-controller", "passive", str(path), "--json"])
    d = json.loads(r.stdout)
    assert d["identified"]["positive"]["F_m"] == pytest.approx(0.285, rel=3e-3)
    assert d["identified"]["negative"]["F_m"] == pytest.approx(0.303, rel=3e-3)
    assert d["identified"]["set_source"] == "the log's controller settings"
    assert path.read_bytes() == before


def test_log_without_recorded_settings_or_phases():
    """A bare log (no meta): pushes from the torque sensor, no set F_m, still identified."""
    bare = passive_test(noise="realistic", seed=0).replace(meta={"source": "x"}, truth={})
    res = passive_analysis(bare, joint="j1", robot=load_robot("mobile-mrr"))
    assert res.identified["set_source"] is None and res.identified["positive"]["F_m_set"] is None
    for d, fm in zip(DIRECTIONS, (0.285, 0.303)):
        assert res.identified[d]["F_m"] == pytest.approx(fm, rel=5e-3)
    assert not any("gear ratio" in n for n in res.notes)
    assumed = passive_analysis(bare, joint="j1")
    assert any("gear ratio 101 of robot mrr-2link" in n for n in assumed.notes)
