"""Wiring a module by hand, to test it without a running system.

Examples
--------
>>> import bvs
>>> from bvs.testing import feed, listen
>>> from bvs.modules.Multiply import Multiply
>>> m = Multiply("double", factor=2)
>>> source = feed(m, "inValue", 21)
>>> out = listen(m, "out")
>>> m.execute() == bvs.Status.OK, out.receive()
(True, 42)
"""

from __future__ import annotations

from typing import Any

from ..connector import InputPort, OutputPort
from ..module import Module


def feed(module: Module, input_name: str, value: Any = None) -> OutputPort:
    """Connect a stand-alone output to ``module``'s input and send ``value`` (unless None).

    Returns the output, so that a test can ``send`` more values through it.
    """
    source = OutputPort("test-source")
    module.inputs[input_name].source = source
    if value is not None:
        source.send(value)
    return source


def listen(module: Module, output_name: str) -> InputPort:
    """Connect a stand-alone input to ``module``'s output (which makes it ``active``)."""
    sink = InputPort("test-sink")
    sink.source = module.outputs[output_name]
    module.outputs[output_name].readers.append(sink)
    return sink
