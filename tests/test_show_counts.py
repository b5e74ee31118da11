"""Every count says on which grid it was obtained; show --plot never draws empty panels (issue 22.1, 22.2)."""
from __future__ import annotations

import numpy as np
import pytest

from engine.analysis import Analysis
from pipelines.views.diagnose import decimals_apart, interference_text
from pipelines.views.plots import _runs_of, plot_curves


def test_a_grid_count_names_its_grid_and_total():
    row = {"is_interfering": True, "n_interfering_angles": 60, "maxima_method": "grid 5°", "start_deg": 0.0,
           "stop_deg": 360.0, "step_deg": 5.0}
    assert interference_text(row) == "interfering at 60 of 73 angles of the 5° grid"


def test_a_refined_count_does_not_pretend_to_be_on_the_input_grid():
    row = {"is_interfering": True, "n_interfering_angles": 73, "maxima_method": "refined", "start_deg": 0.0,
           "stop_deg": 360.0, "step_deg": 1.0}
    text = interference_text(row)
    assert text == "interfering (at 73 angles of the refinement's screening grid)" and "of 361" not in text
    assert interference_text({"is_interfering": False}) == "no interference"


@pytest.mark.parametrize("value, zone, shown", [(0.7504, 0.75, 4), (0.76, 0.75, 2), (0.75, 0.75, 2), (-0.7511, 0.75, 3),
                                               (-4.000000000001, 4.0, 2), (0.1 + 0.2, 0.3, 2)])
def test_deviation_and_zone_are_printed_apart(value, zone, shown):
    d = decimals_apart(value, zone, at_least=2)
    assert d == shown
    if abs(abs(value) - zone) > 1e-9:
        assert f"{abs(value):.{d}f}" != f"{zone:.{d}f}"


def _analysis(lag):
    deg = np.arange(lag.size, dtype=float)
    return Analysis("exact", deg, lag, lag + 400.0, np.zeros(lag.size, np.int64), np.zeros(lag.size, np.int64),
                    np.where(np.isnan(lag), -0.02, 0.005))


def test_runs_of_finds_each_stretch():
    assert _runs_of([False, True, True, False, True]) == [(1, 2), (4, 4)]
    assert _runs_of([]) == []


def test_plot_of_a_reducer_interfering_everywhere_says_so_and_shows_the_clearance(tmp_path):
    import matplotlib.pyplot as plt

    captured = {}
    original = plt.Figure.savefig

    def keep(fig, path, **kw):
        captured["texts"] = [t.get_text() for ax in fig.axes for t in ax.texts]
        captured["titles"] = [ax.get_title() for ax in fig.axes]
        captured["labels"] = [t for ax in fig.axes for t in ax.get_legend_handles_labels()[1]]
        return original(fig, path, **kw)

    plt.Figure.savefig = keep
    try:
        path = plot_curves({"G-X": _analysis(np.full(10, np.nan))}, tmp_path / "p.png", limits_arcsec=(150.0, 500.0))
    finally:
        plt.Figure.savefig = original
    assert path.stat().st_size > 0
    assert any("interferes at every angle" in t for t in captured["texts"])
    assert any("clearance" in t for t in captured["titles"])
    assert "KE limit 150″" in captured["labels"] and any("interfering at 10 of 10 angles" in t for t in captured["labels"])
    assert any("min -20.00 µm" in t for t in captured["labels"])
