"""Moved to :mod:`hrl_teach.experiments.classic_bacon2017` (reproductions live beside the paper's experiments).

This alias keeps ``from hrl_teach.tabular import bacon2017`` working until the notebooks and benchmarks
import the new module; it is the same module object, not a copy.
"""

import sys

from hrl_teach.experiments import classic_bacon2017 as _moved

sys.modules[__name__] = _moved
