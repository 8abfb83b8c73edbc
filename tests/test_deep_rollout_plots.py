"""hrl_teach.deep.rollout and hrl_teach.deep.plots: a frozen agent's episode as data, and the pictures of it.

Hand-set agents (all weights zero, behaviour set by the biases: which option is greedy, which
action each option takes, how likely it ends) make the expected episode known in advance; a
briefly trained batch checks the same properties on a real network.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.quiver import Quiver

from hrl_teach.deep.networks import N_ACTIONS, StackedParams
from hrl_teach.deep.oc_config import preset
from hrl_teach.deep.oc_terminations import quadrant_room
from hrl_teach.deep.option_critic import OptionCriticTrainer
from hrl_teach.deep.plots import plot_greedy_option_map, plot_option_path, plot_termination_maps
from hrl_teach.deep.rollout import Rollout, rollout, rollout_params
from hrl_teach.envs.continuous import ContinuousMaze
from hrl_teach.envs.mazes import get_maze
from hrl_teach.envs.render import option_colors

torch.set_num_threads(1)

MAZE = "one_room_large_obstacle"
EAST, NORTH = 0, 2


def handset(cfg, greedy: int = 0, action_of=(EAST, NORTH), beta_logit: float | None = -30.0) -> StackedParams:
    """One agent whose features are 0 everywhere: Q_Ω = bq (``greedy`` best), option k always takes ``action_of[k]``,
    and β = σ(``beta_logit``) everywhere (None: no termination head)."""
    in_dim = ContinuousMaze(cfg.maze).observation_space.shape[0]
    o, (h1, h2) = cfg.n_options, cfg.hidden
    bq = torch.zeros(1, 1, o)
    bq[0, 0, greedy] = 1.0
    bpi = torch.zeros(1, o, N_ACTIONS)
    for k in range(o):
        bpi[0, k, action_of[k % len(action_of)]] = 20.0
    has_beta = beta_logit is not None
    return StackedParams(
        w1=torch.zeros(1, in_dim, h1),
        b1=torch.zeros(1, 1, h1),
        w2=torch.zeros(1, h1, h2),
        b2=torch.zeros(1, 1, h2),
        wq=torch.zeros(1, h2, o),
        bq=bq,
        wpi=torch.zeros(1, o, h2, N_ACTIONS),
        bpi=bpi,
        wb=torch.zeros(1, h2, o) if has_beta else None,
        bb=torch.full((1, 1, o), float(beta_logit)) if has_beta else None,
    )


def replay_positions(cfg, path: Rollout, start=None) -> np.ndarray:
    """The positions a fresh environment visits under the rollout's actions."""
    env = ContinuousMaze(cfg.maze, max_episode_steps=cfg.max_episode_steps)
    _, info = env.reset(options=None if start is None else {"start": start})
    out = [info["position"]]
    for a in path.actions:
        *_, info = env.step(int(a))
        out.append(info["position"])
    return np.array(out)


def switches_only_at_terminations(path: Rollout) -> bool:
    return not np.any(path.switches & ~path.terminations[:-1])


def new_axes(n: int = 1):
    figure = Figure(figsize=(4 * n, 4), dpi=60)
    FigureCanvasAgg(figure)
    axes = [figure.add_subplot(1, n, i + 1) for i in range(n)]
    return axes if n > 1 else axes[0]


@pytest.fixture(scope="module")
def cfg():
    return preset(maze=MAZE, n_options=2, max_episode_steps=40)


@pytest.fixture(scope="module")
def trained():
    """Two agents trained briefly together (enough for the networks to be far from their start)."""
    trainer = OptionCriticTrainer([preset(maze=MAZE, seed=s, max_episode_steps=200) for s in (0, 1)])
    return trainer.advance(700)


# =========================================================================== rollouts of hand-set agents
def test_a_handset_agent_drives_east_with_one_option_that_never_ends(cfg):
    path = rollout_params(cfg, handset(cfg), max_steps=12)
    assert path.length == 12 and path.truncated and not path.reached_goal
    assert np.all(path.options == 0) and np.all(path.actions == EAST)
    assert path.n_terminations == 0 and not path.switches.any()
    np.testing.assert_allclose(path.positions[:6], [[-2.5 + 0.5 * t, -2.5] for t in range(6)])
    np.testing.assert_array_equal(path.positions, replay_positions(cfg, path))
    np.testing.assert_allclose(path.q, np.tile([1.0, 0.0], (12, 1)))
    assert path.option_lengths.tolist() == [] and path.option_runs.tolist() == [12]  # it never completed
    assert path.usage.tolist() == [12, 0]
    assert path.total_return == pytest.approx(path.rewards.sum()) and path.rewards.shape == (12,)
    assert not path.blocked[:11].any() and path.blocked[11]  # the east wall refuses the twelfth move
    assert rollout_params(cfg, handset(cfg), max_steps=11).stuck_from is None
    at_wall = rollout_params(cfg, handset(cfg), max_steps=14)  # 0.5 m a step: the east wall stops it after 11
    assert at_wall.blocked.tolist() == [False] * 11 + [True] * 3 and at_wall.stuck_from == 11
    np.testing.assert_array_equal(at_wall.positions[11:], np.repeat(at_wall.positions[11:12], 4, axis=0))
    assert at_wall.positions[11, 0] < 3.0 - 0.3  # stopped short of the wall, not in it


def test_beta_one_ends_the_option_every_step_and_the_greedy_option_is_chosen_again(cfg):
    path = rollout_params(cfg, handset(cfg, greedy=1, beta_logit=30.0), max_steps=10)
    assert np.all(path.options == 1) and np.all(path.actions == NORTH)
    assert path.terminations[:-1].all() and not path.terminations[-1]  # the last step ends with the episode
    assert path.n_terminations == 9 and not path.switches.any()
    np.testing.assert_array_equal(path.termination_points, path.positions[1:-1])
    assert path.option_lengths.tolist() == [1] * 9 and path.option_runs.tolist() == [1] * 10
    np.testing.assert_allclose(path.beta, 1.0)


def test_random_options_switch_only_where_an_option_ended(cfg):
    ends = rollout_params(cfg, handset(cfg, beta_logit=30.0), epsilon=1.0, max_steps=30, seed=4)
    assert ends.switches.sum() >= 5  # ε = 1: a coin flip at every termination
    assert switches_only_at_terminations(ends)
    never = rollout_params(cfg, handset(cfg, beta_logit=-30.0), epsilon=1.0, max_steps=30, seed=4)
    assert never.n_terminations == 0 and len(set(never.options.tolist())) == 1
    half = rollout_params(cfg, handset(cfg, beta_logit=0.0), epsilon=1.0, max_steps=40, seed=2)
    assert 5 < half.n_terminations < 35 and switches_only_at_terminations(half)  # β = 1/2: about half the steps


def test_threshold_terminations_are_beta_above_one_half(cfg):
    assert rollout_params(cfg, handset(cfg, beta_logit=0.1), terminations="threshold", max_steps=8).n_terminations == 7
    assert rollout_params(cfg, handset(cfg, beta_logit=-0.1), terminations="threshold", max_steps=8).n_terminations == 0


def test_a_rollout_is_a_function_of_its_seed(cfg):
    params = handset(cfg, beta_logit=0.0)
    runs = [rollout_params(cfg, params, epsilon=0.5, actions="sample", max_steps=30, seed=s) for s in (7, 7, 8)]
    for field in ("positions", "options", "actions", "terminations", "beta", "q", "rewards"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field))
    assert not np.array_equal(runs[0].terminations, runs[2].terminations)


def test_an_option_that_drives_north_from_the_east_side_reaches_the_goal(cfg):
    start = (2.5, -2.5)
    path = rollout_params(cfg, handset(cfg, greedy=1), start=start, max_steps=40)
    assert path.reached_goal and not path.truncated and path.length < 15
    assert path.rewards[-1] == pytest.approx(10.0) and path.n_terminations == 0
    np.testing.assert_array_equal(path.positions, replay_positions(cfg, path, start))
    assert np.hypot(*(path.positions[-1] - get_maze(MAZE).goal)) <= get_maze(MAZE).goal_radius


def test_every_step_variant_ends_every_option():
    cfg = preset(maze=MAZE, n_options=2, termination="every_step")
    path = rollout_params(cfg, handset(cfg, beta_logit=None), epsilon=1.0, max_steps=15, seed=1)
    assert path.terminations[:-1].all() and np.all(path.beta == 1.0)


def test_handset_variant_chooses_by_room_and_ends_at_the_subgoals():
    """Driving east through the south doorway: option 0 (south-west room) ends at its sub-goal just past the doorway
    (0.5, −2.5), and the room's option (1, south-east) takes over."""
    cfg = preset(maze="four_rooms", termination="handset")
    start = (-1.5, -2.5)
    path = rollout_params(cfg, handset(cfg, action_of=(EAST,), beta_logit=None), start=start, max_steps=8)
    arena = get_maze("four_rooms").arena
    assert path.options[0] == quadrant_room(np.array(start), arena) == 0
    assert set(np.unique(path.beta)) <= {0.0, 1.0}
    first = int(np.argmax(path.terminations))
    assert path.terminations[first] and path.options[first] == 0
    assert np.hypot(*(path.termination_points[0] - (0.5, -2.5))) <= 0.5
    assert path.options[first + 1] == quadrant_room(path.positions[first + 1], arena) == 1


def test_bad_arguments_are_refused(cfg):
    params = handset(cfg)
    with pytest.raises(ValueError, match="actions"):
        rollout_params(cfg, params, actions="best")
    with pytest.raises(ValueError, match="terminations"):
        rollout_params(cfg, params, terminations="never")
    with pytest.raises(ValueError, match="one agent"):
        rollout_params(cfg, StackedParams(*(None if t is None else torch.cat([t, t]) for t in params)))
    with pytest.raises(ValueError, match="termination head"):
        rollout_params(cfg, handset(cfg, beta_logit=None))
    with pytest.raises(ValueError, match="epsilon"):
        rollout_params(cfg, params, epsilon=1.5)


# =========================================================================== rollouts of a trained agent
def test_a_trained_agent_rolls_out_deterministically_and_leaves_the_trainer_alone(trained):
    before = [t.detach().clone() for t in trained.all_params().tensors()]
    steps = trained.steps
    a = rollout(trained, 1, epsilon=0.3, actions="sample", max_steps=80, seed=3)
    b = rollout(trained, 1, epsilon=0.3, actions="sample", max_steps=80, seed=3)
    for field in ("positions", "options", "actions", "terminations", "beta", "q"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert trained.steps == steps
    for x, y in zip(before, trained.all_params().tensors(), strict=True):
        assert torch.equal(x, y)
    np.testing.assert_array_equal(a.positions, replay_positions(trained.configs[1], a))
    assert switches_only_at_terminations(a)
    assert a.q.shape == (a.length, 4) and a.beta.shape == (a.length,) and np.all((a.beta >= 0) & (a.beta <= 1))
    with pytest.raises(ValueError, match="agent"):
        rollout(trained, 2)


def test_rollout_values_are_the_trainers_maps_at_the_start(trained):
    """Q_Ω at the start equals the trainer's own map there (a grid of 1 m has a cell centre on the start)."""
    maps = trained.maps(resolution=1.0)
    for agent in (0, 1):
        path = rollout(trained, agent, max_steps=5)
        np.testing.assert_array_equal(path.positions[0], (-2.5, -2.5))
        i, j = int(np.flatnonzero(maps["y"] == -2.5)[0]), int(np.flatnonzero(maps["x"] == -2.5)[0])
        np.testing.assert_allclose(path.q[0], maps["q"][agent, :, i, j], rtol=1e-6, atol=1e-6)
        assert path.options[0] == maps["greedy_option"][agent, i, j]  # ε = 0: the greedy option
        assert path.actions[0] == maps["greedy_action"][agent, path.options[0], i, j]  # and its greedy action


# =========================================================================== plots
@pytest.fixture(scope="module")
def maps():
    trainer = OptionCriticTrainer([preset(maze=MAZE, seed=s, n_options=3) for s in (0, 1)])
    return trainer.maps(resolution=0.25)


def test_option_path_colours_each_step_by_its_option_and_circles_the_terminations(cfg):
    path = rollout_params(cfg, handset(cfg, beta_logit=0.0), epsilon=1.0, max_steps=25, seed=5)
    ax = plot_option_path(path, maze=MAZE, ax=new_axes())
    lines = [c for c in ax.collections if isinstance(c, LineCollection) and len(c.get_segments()) == path.length]
    assert len(lines) == 1
    np.testing.assert_allclose(lines[0].get_colors(), option_colors(2)[path.options])
    circles = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_markerfacecolor() == "none"]
    assert len(circles) == 1
    np.testing.assert_allclose(np.column_stack(circles[0].get_data()), path.termination_points)
    assert f"{path.n_terminations} terminations" in ax.get_title()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"option ended ({path.n_terminations})" in labels and any(s.startswith("option 0") for s in labels)


def test_greedy_option_map_is_one_categorical_image_under_the_walls(maps):
    ax = plot_greedy_option_map(maps, 1, maze=MAZE, ax=new_axes())
    images = [im for im in ax.get_children() if isinstance(im, AxesImage)]
    assert len(images) == 1
    data = images[0].get_array()
    free = maps["free"]
    np.testing.assert_array_equal(data.mask, ~free)
    np.testing.assert_array_equal(data.data[free], maps["greedy_option"][1][free])
    assert images[0].get_clim() == (-0.5, 2.5)
    np.testing.assert_allclose(images[0].cmap(np.arange(3) / 2.0)[:, :3], option_colors(3)[:, :3], atol=0.02)
    assert any(isinstance(c, Quiver) for c in ax.collections)
    assert len(ax.get_legend().get_texts()) == 3
    walls = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert walls and to_rgba(walls[0].get_colors()[0]) == to_rgba("#222222")


def test_termination_maps_draw_one_panel_per_option_on_a_shared_scale(maps):
    axes = plot_termination_maps(maps, 0, maze=MAZE, axes=new_axes(3))
    assert len(axes) == 3
    for w, ax in enumerate(axes):
        images = [im for im in ax.get_children() if isinstance(im, AxesImage)]
        assert len(images) == 1 and images[0].get_clim() == (0.0, 1.0)
        data = images[0].get_array()
        np.testing.assert_allclose(data.data[maps["free"]], maps["termination"][0, w][maps["free"]])
        assert data.mask[~maps["free"]].all()
        assert ax.get_title().startswith(f"option {w}: β(s, ω)")
    assert len(axes[0].figure.axes) == 4  # three panels and the colour bar
    with pytest.raises(ValueError, match="one Axes per option"):
        plot_termination_maps(maps, 0, maze=MAZE, axes=new_axes(2))
    with pytest.raises(ValueError, match="agent"):
        plot_termination_maps(maps, 5, maze=MAZE)
