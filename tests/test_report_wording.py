"""Report and summary say what they mean: a fault found as the truth says is a pass; a warning
names itself."""

from mrrtool.report import summarise

TRUTH = {"fault_type": "ramp", "fault_joint": "j2", "fault_time": 9.5}


def detection(alarms: dict, truth: dict | None = None) -> dict:
    joints = [{"name": n, "alarm": bool(kind), "fault_type": kind or None, "first_alarm_s": 9.52 if kind else None}
              for n, kind in alarms.items()]
    return {"schema": "mrrtool.detection/1", "joints": joints, **({"truth": truth} if truth else {})}


def test_an_injected_fault_found_is_a_pass():
    status, finding, _ = summarise(detection({"j1": None, "j2": "ramp"}, TRUTH))
    assert status == "ok"
    assert finding == "fault detected on j2 (ramp); truth: ramp on j2 at 9.5 s (pass)"


def test_a_missed_fault_or_a_false_alarm_is_a_warning():
    status, finding, _ = summarise(detection({"j1": None, "j2": None}, TRUTH))
    assert (status, finding) == ("warning", "no fault detected; truth: ramp on j2 at 9.5 s (MISSED)")
    status, finding, _ = summarise(detection({"j1": "saturated", "j2": "ramp"}, TRUTH))
    assert status == "warning" and finding.endswith("(pass) (FALSE ALARM on j1)")
    status, finding, _ = summarise(detection({"j1": "ramp"}, {"fault_type": "none", "fault_joint": "j1"}))
    assert (status, finding) == ("warning", "fault detected on j1 (ramp); truth: no fault (FALSE ALARM on j1)")


def test_without_truth_an_alarm_is_a_finding():
    assert summarise(detection({"j2": "ramp"}))[0] == "finding"
    assert summarise(detection({"j1": None}, {"fault_type": "none", "fault_joint": "j1"}))[:2] == (
        "ok", "no fault detected; truth: no fault (pass)")


def test_a_path_warning_is_named_in_the_headline():
    path = {"schema": "mrrtool.path/1", "open_angle_deg": 90.0, "validation": {"all_valid": True},
            "warnings": ["with J2/J3 locked at theta2d/theta3d the arm holds the door at 9.0 deg"]}
    status, finding, _ = summarise(path)
    assert status == "warning"
    assert finding == ("base path to 90 °: every sample valid; warning: with J2/J3 locked at "
                       "theta2d/theta3d the arm holds the door at 9.0 deg")
    assert summarise({**path, "warnings": []})[:2] == ("ok", "base path to 90 °: every sample valid")


def test_friction_and_door_warnings_are_named_in_the_headline():
    friction = {"schema": "mrrtool.friction/2", "method": "lsq",
                "joints": [{"name": "j1", "B": 0.1, "warnings": []},
                           {"name": "j2", "B": 0.1, "warnings": ["joint j2: g2 is poorly determined", "second"]}]}
    assert summarise(friction)[:2] == ("warning", "Eq. (2.22) friction identified for 2 joint(s) (lsq); "
                                                  "warning: joint j2: g2 is poorly determined (+1 more)")
    door = {"schema": "mrrtool.door/1", "radius_m": 0.84, "arc_deg": 12.0, "fit": "pose-aided",
            "warnings": ["the arc is tilted 3.0 deg"]}
    assert summarise(door)[:2] == ("warning", "door r = 0.84 m from a 12 ° arc (pose-aided); warning: the arc is tilted 3.0 deg")
