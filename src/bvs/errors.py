"""Exception types of the framework.

Library code never exits the process: every failure is one of these exceptions,
with a message that names the file, line, module, option or connector at fault.
"""


class BVSError(Exception):
    """Base class of every error raised by the framework."""


class ConfigError(BVSError):
    """A config file, option value or module spec is malformed.

    The message starts with ``file:line:`` when the fault has a location.
    """


class ConnectError(BVSError):
    """A connection between two modules cannot be made."""


class LoaderError(BVSError):
    """A module library cannot be found, imported or instantiated."""
