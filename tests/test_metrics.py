"""The paper's stopping rules and option lengths, on hand-made episode sequences."""

import numpy as np

from hrl_teach.metrics import OptionCriticStopping, PPOStopping, convergence_time, option_durations


def test_option_critic_rule_needs_21_quiet_episodes_after_a_path_under_50():
    lengths = [1000, 300, 60, 45] + [47] * 20
    steps, converged = convergence_time(lengths)
    assert not converged and steps == sum(lengths)  # only 20 quiet episodes so far
    steps, converged = convergence_time([*lengths, 50])  # the 21st: 50 does not exceed the threshold
    assert converged and steps == sum(lengths) + 50


def test_option_critic_rule_resets_on_improvement_and_on_long_episodes():
    rule = OptionCriticStopping()
    for length in [45] + [46] * 10 + [44] + [46] * 20:  # the 44 improves: the count restarts
        assert not rule.update(length)
    assert rule.best == 44 and rule.quiet_episodes == 20
    rule.update(51)  # exceeds the threshold: restarts again
    assert rule.quiet_episodes == 0 and not rule.stopped
    assert rule.best_at_step == 45 + 460 + 44


def test_best_path_must_be_under_the_threshold():
    steps, converged = convergence_time([50] * 100)  # 50 is not under 50
    assert not converged and steps == 5000


def test_step_cap_stops_without_converging():
    rule = OptionCriticStopping(step_cap=2500)
    steps, converged = convergence_time([1000] * 10, rule)
    assert steps == 3000 and not converged and rule.stopped


def test_ppo_rule_last_20_under_50():
    lengths = [200] + [49] * 19
    assert convergence_time(lengths, PPOStopping()) == (200 + 49 * 19, False)
    steps, converged = convergence_time([*lengths, 10], PPOStopping())
    assert converged and steps == 200 + 49 * 19 + 10
    steps, converged = convergence_time([49] * 19 + [50] + [49] * 19, PPOStopping())
    assert not converged


def test_option_durations():
    # option 0 for 3 steps (terminates), option 0 again for 2, option 2 for 1 (switch without β), option 1 to the end
    options = [0, 0, 0, 0, 0, 2, 1, 1]
    ends = [False, False, True, False, False, False, False, False]
    np.testing.assert_array_equal(option_durations(options, ends, unfinished=True), [3, 2, 1, 2])
    np.testing.assert_array_equal(option_durations(options, ends), [3, 2, 1])  # option 1 was cut off
    np.testing.assert_array_equal(option_durations(options, [*ends[:-1], True]), [3, 2, 1, 2])  # β ended it
    assert option_durations([3] * 5, [False] * 5).size == 0  # one option ran the whole episode
    np.testing.assert_array_equal(option_durations([3] * 5, [False] * 5, unfinished=True), [5])
    assert option_durations([], []).size == 0
