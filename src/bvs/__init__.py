"""BVS: a modular vision framework for guiding blind and visually impaired people.

The public API is what a module author and a client need::

    import bvs

    class Counter(bvs.Module):
        out = bvs.Output(int)
        def execute(self):
            self.out.send(self.info.round)

    with bvs.BVS(config="system.conf") as system:
        system.step(10)
"""

from .config import Config
from .connector import Input, Output
from .errors import BVSError, ConfigError, ConnectError, LoaderError, SetupError
from .info import RunSummary
from .module import Module
from .option import Option
from .status import Status

__all__ = [
    "BVS", "BVSError", "Config", "ConfigError", "ConnectError", "Input", "LoaderError",
    "Module", "Option", "Output", "RunSummary", "SetupError", "Status",
]
__version__ = "0.1.0"


def __getattr__(name: str):  # the client API pulls in threads and the loader: load lazily
    if name == "BVS":
        from .framework import BVS

        return BVS
    raise AttributeError(f"module 'bvs' has no attribute {name!r}")
