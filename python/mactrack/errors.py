"""The exceptions mactrack raises on purpose.

Every error a user can cause (a typo in a config file, an argument out of range, a robot that
stops answering) is one of these, and its message names the key or argument, its value and
what was expected.  The command-line tool prints such an error as one line, without a
traceback.
"""

from __future__ import annotations


class MactrackError(Exception):
    """Base class of the errors mactrack raises on purpose."""

    #: Exit status the command-line tool uses for this kind of error.
    exit_code = 1


class ConfigError(MactrackError, ValueError):
    """A configuration key or argument is unknown, of the wrong type, or out of range."""

    exit_code = 2


class LinkError(MactrackError):
    """The serial link to the robot failed: no valid reply, a closed port, a protocol error."""

    exit_code = 1
