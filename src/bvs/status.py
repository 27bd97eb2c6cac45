"""Module execution status (thesis 3.2.2)."""

from enum import IntEnum


class Status(IntEnum):
    """What a module's ``execute()`` reports to the control.

    ``OK``
        The round went normally. Returning ``None`` means the same.
    ``NOINPUT``
        Nothing to do this round (counted, logged at debug level).
    ``FAIL``
        The round failed; the module's message is logged and counted.
    ``WAIT``
        The module is waiting for something (counted, no other effect).
    ``DONE``
        The module has finished for good: the framework unloads it.
    ``SHUTDOWN``
        Ask the system to stop. It drains (runs one further round per pool)
        so that data in flight reaches the last module, then stops cleanly.
    """

    OK = 0
    NOINPUT = 1
    FAIL = 2
    WAIT = 3
    DONE = 4
    SHUTDOWN = 5
