"""The one exception type for bad input: a user can fix it, and its message says how.

Every input problem (a maze file, a config, a command-line value, a results folder) raises
:class:`UserError` or a subclass, with a one-line message that names the problem and the fix.
The command line prints that line and exits with status 2; anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

__all__ = ["UserError"]


class UserError(ValueError):
    """Bad input; ``str(error)`` is one line naming the problem and the fix."""
