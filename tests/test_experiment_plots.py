"""hrl_teach.experiments.plots: the experiments' bar charts and ξ sweeps, on small hand-made agents tables.

No training: each table is a few rows whose means and confidence intervals are known, and
the tests read the drawn artists back (bar heights, whisker ends, marker positions).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.container import BarContainer, ErrorbarContainer

from hrl_teach.experiments.plots import plot_convergence, plot_learning_curves, plot_xi_sweep
from hrl_teach.stats import mean_ci


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def agents_table() -> pd.DataFrame:
    """Two agents × three seeds; OC's seed 2 never found a path (best length ∞)."""
    return pd.DataFrame(
        {
            "agent": ["PPO"] * 3 + ["OC"] * 3,
            "maze": ["four_rooms"] * 6,
            "seed": [0, 1, 2] * 2,
            "convergence_steps": [100.0, 140.0, 120.0, 60.0, 80.0, 130.0],
            "best_length": [20.0, 22.0, 27.0, 30.0, 34.0, math.inf],
        }
    )


def bar_heights(ax) -> list[float]:
    (bars,) = [c for c in ax.containers if isinstance(c, BarContainer)]
    return [p.get_height() for p in bars.patches]


def whiskers(ax) -> list[tuple[float, float, float]]:
    """(x, low, high) of every error bar on ``ax``."""
    out = []
    for container in ax.containers:
        if isinstance(container, ErrorbarContainer):
            _, _, (segments,) = container.lines
            assert isinstance(segments, LineCollection)
            for seg in segments.get_segments():
                (x0, y0), (x1, y1) = seg
                assert x0 == pytest.approx(x1)
                out.append((x0, min(y0, y1), max(y0, y1)))
    return out


def dots(ax) -> np.ndarray:
    return np.concatenate([c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)])


def paper_marker(ax):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("paper")]
    return line


# --------------------------------------------------------------------------- plot_convergence
def test_bars_are_the_group_means_in_first_seen_order():
    agents = agents_table()
    ax = plot_convergence(agents, "agent")
    assert bar_heights(ax) == pytest.approx([120.0, 90.0])
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["PPO\nn = 3", "OC\nn = 3"]
    assert ax.get_ylabel() == "convergence time (steps)"


def test_whiskers_are_mean_ci():
    agents = agents_table()
    ax = plot_convergence(agents, "agent")
    got = whiskers(ax)
    assert len(got) == 2
    for (_x, low, high), (_, group) in zip(got, agents.groupby("agent", sort=False), strict=True):
        _, ci_low, ci_high = mean_ci(group["convergence_steps"])
        assert (low, high) == pytest.approx((ci_low, ci_high))
    assert [x for x, _, _ in got] == pytest.approx([0.0, 1.0])


def test_ci_level_is_a_parameter():
    agents = agents_table()
    wide = whiskers(plot_convergence(agents, "agent"))
    narrow = whiskers(plot_convergence(agents, "agent", confidence=0.5))
    _, low, high = mean_ci(agents.convergence_steps[:3], 0.5)
    assert narrow[0][1:] == pytest.approx((low, high))
    assert narrow[0][2] - narrow[0][1] < wide[0][2] - wide[0][1]


def test_every_seed_is_a_dot():
    agents = agents_table()
    ax = plot_convergence(agents, "agent")
    xy = dots(ax)
    assert sorted(xy[:, 1]) == sorted(agents["convergence_steps"])
    # each seed's dot sits on its own bar
    assert np.all(np.abs(xy[:3, 0] - 0.0) < 0.3) and np.all(np.abs(xy[3:, 0] - 1.0) < 0.3)


def test_paper_markers_at_the_given_values_beside_their_bars():
    ax = plot_convergence(agents_table(), "agent", paper={"PPO": 459396.8, "OC": 175055.6})
    line = paper_marker(ax)
    x, y = line.get_xdata(), line.get_ydata()
    assert list(y) == pytest.approx([459396.8, 175055.6])
    bars = next(c for c in ax.containers if isinstance(c, BarContainer)).patches
    for xi, bar in zip(x, bars, strict=True):
        assert bar.get_x() + bar.get_width() < xi < bar.get_x() + 1.0  # right of its bar, left of the next
    assert line.get_linestyle() == "None"


def test_paper_may_name_some_groups_not_none():
    ax = plot_convergence(agents_table(), "agent", paper={"OC": 5.0, "SAC": 1.0})
    line = paper_marker(ax)
    assert list(line.get_ydata()) == [5.0]
    assert line.get_xdata()[0] > 1.0  # beside the second bar, OC's
    with pytest.raises(ValueError, match="none of the groups"):
        plot_convergence(agents_table(), "agent", paper={"oc": 1.0})


def test_path_length_drops_non_finite_values():
    agents = agents_table()
    ax = plot_convergence(agents, "agent", column="best_length")
    assert bar_heights(ax) == pytest.approx([23.0, 32.0])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["PPO\nn = 3", "OC\nn = 2 of 3"]
    _, low, high = mean_ci([30.0, 34.0])
    assert whiskers(ax)[1][1:] == pytest.approx((low, high))
    assert np.isfinite(dots(ax)).all() and len(dots(ax)) == 5
    assert ax.get_ylabel() == "shortest path (steps)"


def test_a_group_without_two_finite_values_has_no_whisker():
    agents = pd.DataFrame({"agent": ["a", "a", "b", "c"], "best_length": [10.0, 12.0, 7.0, math.inf]})
    ax = plot_convergence(agents, "agent", column="best_length")
    assert bar_heights(ax) == pytest.approx([11.0, 7.0, 0.0])  # "c": no finite value, no bar
    assert [x for x, _, _ in whiskers(ax)] == pytest.approx([0.0])


def test_several_by_columns_make_tuple_groups():
    agents = pd.concat([agents_table(), agents_table().assign(maze="one_room_large_obstacle")], ignore_index=True)
    ax = plot_convergence(agents, ["maze", "agent"], paper={("four_rooms", "OC"): 175055.6})
    assert len(bar_heights(ax)) == 4
    assert ax.get_xticklabels()[1].get_text() == "four_rooms / OC\nn = 3"
    assert list(paper_marker(ax).get_ydata()) == [175055.6]


def test_numeric_groups_are_labelled_with_their_column():
    agents = pd.DataFrame({"xi": [0.0, 0.0, 0.05, 0.05], "convergence_steps": [1.0, 2.0, 3.0, 4.0]})
    ax = plot_convergence(agents, "xi")
    assert ax.get_xticklabels()[1].get_text() == "xi 0.05\nn = 2"


def test_draws_on_the_given_axes():
    _, ax = plt.subplots()
    assert plot_convergence(agents_table(), "agent", ax) is ax


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"by": "variant"}, "no column 'variant'"),
        ({"by": "agent", "column": "mean_option_length"}, "no column 'mean_option_length'"),
        ({"by": []}, "at least one column"),
    ],
)
def test_missing_columns_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        plot_convergence(agents_table(), **kwargs)


def test_not_a_dataframe_or_empty_is_an_error():
    with pytest.raises(ValueError, match="must be a DataFrame"):
        plot_convergence([1, 2], "agent")
    with pytest.raises(ValueError, match="no rows"):
        plot_convergence(agents_table().iloc[:0], "agent")


# --------------------------------------------------------------------------- plot_xi_sweep
PAPER = pd.DataFrame(
    {"xi": [0.0, 0.05, 0.1], "option_length": [1.033, 8.655, 33.392], "convergence": [91826.2, 239664.8, 500335.6]}
)


def sweep_table() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "xi": [0.1, 0.1, 0.0, 0.0, 0.05, 0.05],
            "mean_option_length": [80.0, 100.0, 1.0, 1.02, 2.0, math.nan],
            "convergence_steps": [500.0, 480.0, 130.0, 110.0, 200.0, 260.0],
        }
    )


def ours_line(ax):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "ours (mean)"]
    return line


def test_sweep_means_per_xi_sorted_by_xi():
    ax = plot_xi_sweep(sweep_table(), PAPER)
    line = ours_line(ax)
    assert list(line.get_xdata()) == [0.0, 0.05, 0.1]
    assert list(line.get_ydata()) == pytest.approx([1.01, 2.0, 90.0])  # NaN of ξ = 0.05 dropped
    assert ax.get_yscale() == "log"  # option lengths: log by default
    assert ax.get_xlabel() == "termination regulariser ξ"


def test_sweep_whiskers_are_mean_ci_and_need_two_values():
    agents = sweep_table()
    got = whiskers(plot_xi_sweep(agents, PAPER))
    assert [x for x, _, _ in got] == pytest.approx([0.0, 0.1])  # ξ = 0.05 has one finite value: no whisker
    for x, low, high in got:
        _, ci_low, ci_high = mean_ci(agents.loc[agents.xi == x, "mean_option_length"])
        assert (low, high) == pytest.approx((ci_low, ci_high))


def test_sweep_paper_line_is_the_paper_column():
    ax = plot_xi_sweep(sweep_table(), PAPER.iloc[::-1], column="convergence_steps", paper_column="convergence")
    line = paper_marker(ax)
    assert list(line.get_xdata()) == [0.0, 0.05, 0.1]
    assert list(line.get_ydata()) == pytest.approx([91826.2, 239664.8, 500335.6])
    assert ax.get_yscale() == "linear"
    assert ax.get_ylabel() == "convergence time (steps)"
    assert ours_line(ax).get_ydata() == pytest.approx([120.0, 230.0, 490.0])


def test_sweep_seeds_are_dots_at_their_xi():
    xy = dots(plot_xi_sweep(sweep_table(), None, logy=False))
    assert len(xy) == 5  # the NaN is not drawn
    assert sorted(map(tuple, xy)) == sorted([(0.0, 1.0), (0.0, 1.02), (0.05, 2.0), (0.1, 80.0), (0.1, 100.0)])


@pytest.mark.parametrize(
    ("agents", "paper", "kwargs", "match"),
    [
        (sweep_table().drop(columns="xi"), PAPER, {}, "no column 'xi'"),
        (sweep_table(), PAPER, {"column": "best_length"}, "no column 'best_length'"),
        (sweep_table(), PAPER, {"paper_column": "path"}, "paper has no column 'path'"),
        (sweep_table(), PAPER.drop(columns="xi"), {}, "paper has no column 'xi'"),
    ],
)
def test_sweep_missing_columns_are_clear_errors(agents, paper, kwargs, match):
    with pytest.raises(ValueError, match=match):
        plot_xi_sweep(agents, paper, **kwargs)


def test_learning_curves_draw_one_line_per_agent_and_one_legend_entry_per_label():
    # two ξ values × two seeds; each agent's episodes must stay one line, never joined to another's
    rows = []
    for agent, xi in enumerate((0.0, 0.0, 0.1, 0.1)):
        for e in range(5):
            rows.append({"condition": "sweep", "agent": agent, "xi": xi, "length": 100 - e, "steps": 100 * (e + 1)})
    ax = plot_learning_curves(pd.DataFrame(rows), label="xi", window=1, threshold=None)
    lines = ax.get_lines()
    assert len(lines) == 4
    for line in lines:
        assert np.all(np.diff(line.get_xdata()) > 0)  # steps only go forward within a line
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["xi 0.0", "xi 0.1"]
    assert lines[0].get_color() == lines[1].get_color() != lines[2].get_color()
    plt.close(ax.figure)
