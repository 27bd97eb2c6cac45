"""The interactive daemon shell of ``bvs run`` (thesis 3.2.1)."""

from .commands import Shell

__all__ = ["Shell"]
