"""plot_* helpers (issue 13): they draw a result on the axes given (or new
ones) and return them, so the commands, a report or a notebook share them;
the commands save what they return."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from agb_tools.figures import plot_campbell, plot_unbalance
from agb_tools.plotting import pyplot


def test_plot_campbell_draws_on_the_given_axes() -> None:
    s = np.linspace(0.0, 6000.0, 4)
    c = SimpleNamespace(speeds_rpm=s, freq_hz=np.column_stack([100 + 0 * s, 120 + s / 600]),
                        direction=np.array([["B", "F"]] * 4),
                        critical=[{"rpm": 6000.0, "freq_hz": 100.0, "whirl": "B"}])
    plt = pyplot()
    fig, ax = plt.subplots()
    assert plot_campbell(c, ax=ax) is ax
    assert len(ax.lines) == 2 * 4 + 1 + 1            # per branch: line + 3 markers; 1X; the critical
    assert ax.get_xlabel() == "spin speed [rpm]"
    plt.close(fig)
    ax2 = plot_campbell(c)                            # new axes
    assert ax2.figure is not fig
    plt.close(ax2.figure)


def test_plot_unbalance_draws_amplitude_and_phase() -> None:
    s = np.array([1000.0, 2000.0, 3000.0])
    u = {"speeds_rpm": s, "amp_x": np.array([1e-6, 2e-6, 1e-6]), "amp_y": np.array([1e-6, 2e-6, 1e-6]),
         "major_axis": np.array([1e-6, 2e-6, 1e-6]), "phase_x_deg": np.array([0.0, 90.0, 180.0]),
         "phase_y_deg": np.array([90.0, 180.0, 270.0])}
    a1, a2 = plot_unbalance(u, unbalance_kgm=3e-6, node=6)
    assert "m e = 3.0 g mm" in a1.get_title() and "node 6" in a1.get_title()
    np.testing.assert_allclose(a1.lines[0].get_ydata(), u["amp_x"] * 1e6)
    pyplot().close(a1.figure)
