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


class ModuleConfigError(BVSError):
    """An option of a module names something that does not work: missing calibration
    shots, a codec the video writer refuses, a camera or file that does not open.

    The message is one line naming the module and the option:
    ``module 'rec', option recordFOURCC: ...``.
    """

    def __init__(self, module_id: str, option: str, message: str) -> None:
        super().__init__(f"module {module_id!r}, option {option}: {message}")
        self.module_id, self.option, self.message = module_id, option, message

    def __reduce__(self):  # picklable despite the three-argument constructor
        return type(self), (self.module_id, self.option, self.message)


class SetupError(BVSError):
    """A module failed in its constructor or ``setup()``; ``bvs run`` exits 1 for it."""
