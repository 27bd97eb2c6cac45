"""What connector and option declarations share: a config name that defaults to the
attribute name they are assigned to in the class body."""

from __future__ import annotations


class Declaration:
    """Base of :class:`~bvs.connector.Input`, :class:`~bvs.connector.Output` and
    :class:`~bvs.option.Option`."""

    name: str | None = None
    attr: str | None = None

    def __set_name__(self, owner: type, attr: str) -> None:
        self.attr = attr
        if self.name is None:
            self.name = attr
