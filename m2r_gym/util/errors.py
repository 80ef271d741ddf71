"""The one exception type that marks a failure as the user's to fix, not a bug.

``m2r`` (:func:`m2r_gym.cli.main`) prints a user error as one line, ``m2r COMMAND: error: ...``, and exits
with status 2; any other exception is a bug and keeps its traceback. A user error is one of:

- a :class:`ValueError`: a bad option value, an unknown name, a malformed file (``ConfigError`` and
  ``AssemblyError`` are ``ValueError``\\ s);
- an :class:`OSError`: a file that is not there, cannot be read or cannot be written;
- a :class:`UserError`: anything else the user can change, such as a missing optional library, no display for
  a window, no Ray head at ``--address``, a checkout a command needs, or a check that failed (``m2r soak``,
  ``m2r docs --check``).
"""

from __future__ import annotations


class UserError(RuntimeError):
    """A command cannot do what was asked, for a reason the user can fix (see the module's list). A
    :class:`RuntimeError`, as these failures were before they had a type of their own."""


#: what :func:`m2r_gym.cli.main` prints as one line
USER_ERRORS = (ValueError, OSError, UserError)
