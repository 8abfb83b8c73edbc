"""Moved to :mod:`hrl_teach.experiments.classic_sutton1999` (reproductions live beside the paper's experiments).

This alias keeps ``from hrl_teach.tabular import sutton1999`` working until the notebooks and benchmarks
import the new module; it is the same module object, not a copy.
"""

import sys

from hrl_teach.experiments import classic_sutton1999 as _moved

sys.modules[__name__] = _moved
