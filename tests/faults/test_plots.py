from mrrtool.faults.detector import detect
from mrrtool.plots.faults import plot_detection


def test_plot_layout(robot, simlog):
    log = simlog("free-swinging", "j1", noise="none")
    fig = plot_detection(detect(log, robot, history=True))
    axes = fig.axes
    assert len(axes) == 6  # 2 joints × (τ_f vs τ̂_f, e with threshold, zoom)
    assert "j1: filtered torque" == axes[0].get_title()
    labels = [ln.get_label() for ln in axes[0].get_lines()]
    assert labels[:2] == ["τ_f (filtered command)", "τ̂_f (estimate)"]
    zoom = axes[2]
    assert "free-swinging" in zoom.get_title()
    lo, hi = zoom.get_xlim()
    assert lo < 29.0 < hi and hi - lo < 0.5
    assert any(ln.get_label().startswith("alarm") for ln in axes[1].get_lines())
