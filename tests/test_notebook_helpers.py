"""hrl_teach.notebook: the helpers the course notebooks share (show, smooth, plot_curve, log_steps_axis, report)."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from IPython.display import Code, Image

from hrl_teach import notebook as nbh
from hrl_teach.errors import UserError
from hrl_teach.tabular import td


def test_smooth_is_a_moving_average_of_valid_windows():
    np.testing.assert_allclose(nbh.smooth([1, 2, 3, 4, 5], 2), [1.5, 2.5, 3.5, 4.5])
    np.testing.assert_allclose(nbh.smooth([1, 2, 3, 4, 5], 5), [3.0])
    np.testing.assert_allclose(nbh.smooth([4, 8], 1), [4.0, 8.0])


def test_smooth_keeps_rows_apart_and_the_dimension():
    rows = np.array([[0.0, 0.0, 3.0, 3.0], [1.0, 2.0, 3.0, 4.0]])
    out = nbh.smooth(rows, 3)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, [[1.0, 2.0], [2.0, 3.0]])
    assert nbh.smooth(np.arange(6.0), 3).ndim == 1


@pytest.mark.parametrize("window", [0, 6, 2.5, None])
def test_smooth_rejects_windows_that_do_not_fit(window):
    with pytest.raises(UserError, match="window"):
        nbh.smooth(np.arange(5.0), window)


def test_smooth_rejects_three_dimensions():
    with pytest.raises(UserError, match="1-D or 2-D"):
        nbh.smooth(np.zeros((2, 2, 2)), 1)


def test_plot_curve_draws_the_median_and_quartile_band():
    fig, ax = plt.subplots()
    runs = np.array([[10.0, 10.0, 10.0], [20.0, 20.0, 20.0], [60.0, 60.0, 60.0]])
    line = nbh.plot_curve(ax, runs, "three seeds", 2, color="C3")
    np.testing.assert_allclose(line.get_xdata(), [2, 3])  # counted from the window
    np.testing.assert_allclose(line.get_ydata(), [20.0, 20.0])  # the median seed, not the mean (30)
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == pytest.approx(15.0) and band.max() == pytest.approx(40.0)  # 25th and 75th percentiles
    assert line.get_label() == "three seeds"
    plt.close(fig)


def test_log_steps_axis_uses_plain_numbers():
    fig, ax = plt.subplots()
    ax.plot([1, 2, 3], [20, 200, 2000])
    assert nbh.log_steps_axis(ax) is ax
    assert ax.get_yscale() == "log"
    ax.set_ylim(10, 5000)
    fig.canvas.draw()
    ticks = [t for t in ax.get_yticks() if 10 <= t <= 5000]
    np.testing.assert_allclose(ticks, [10, 20, 50, 100, 200, 500, 1000, 2000, 5000])
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert not any("10^" in t or "times" in t for t in labels), labels  # no 2×10¹
    plt.close(fig)


def test_show_displays_the_library_source(monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    nbh.show([td.q_learning_update, td.sarsa_update])
    nbh.show(td.q_learning_update)  # one function alone works too
    assert [type(s) for s in shown] == [Code, Code, Code]
    assert "def q_learning_update" in shown[0].data and "def sarsa_update" in shown[1].data
    assert shown[0].data == shown[2].data


def test_show_names_what_is_not_a_function():
    with pytest.raises(UserError, match="library functions"):
        nbh.source_of(3)


def test_report_prints_the_claim_ours_and_the_checks(tmp_path, monkeypatch, capsys):
    png = tmp_path / "fig.png"
    fig, ax = plt.subplots()
    fig.savefig(png)
    plt.close(fig)
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    result = SimpleNamespace(
        path=png,
        claim="Paper: options help. Ours: agrees: they do.",
        data={"checks": {"faster": True, "exact": False}},
    )
    nbh.report(result)
    assert len(shown) == 1 and isinstance(shown[0], Image)
    assert capsys.readouterr().out.splitlines() == [
        "Paper: options help.",
        "Ours: agrees: they do.",
        "  ✓ faster",
        "  ✗ exact",
    ]
    nbh.report(SimpleNamespace(path=png, claim="One line only.", data=None))
    assert capsys.readouterr().out == "One line only.\n"


def test_sized_has_three_levels(monkeypatch):
    monkeypatch.delenv("HRL_TEACH_FAST", raising=False)
    assert nbh.sized(False, paper=500_000, default=12_000, fast=3_000) == 12_000
    assert nbh.sized(True, paper=500_000, default=12_000, fast=3_000) == 500_000
    monkeypatch.setenv("HRL_TEACH_FAST", "1")
    assert nbh.sized(False, paper=500_000, default=12_000, fast=3_000) == 3_000
    assert nbh.sized(True, paper=500_000, default=12_000, fast=3_000) == 500_000  # the flag wins: asked for by hand
