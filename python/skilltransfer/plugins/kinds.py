"""Plugin kinds are declared next to their base class, not in a table of the registry.

A kind is a name (``tasklets``), an entry-point group (``skilltransfer.tasklets``) and an abstract
base class that documents the contract. A base class declares its kind with
:func:`plugin_kind`; the registry serves every declared kind. The framework's own kinds are
declared when :mod:`skilltransfer.plugins` is imported; a third-party package may declare a kind
of its own the same way (its kind exists once its module is imported).

Examples
--------
>>> from abc import ABC, abstractmethod
>>> from skilltransfer.plugins import plugin_kind, KINDS
>>> @plugin_kind("doc_examples", group="skilltransfer.doc_examples")
... class DocExample(ABC):
...     @abstractmethod
...     def run(self) -> None: ...
>>> KINDS["doc_examples"][0]
'skilltransfer.doc_examples'
"""

from __future__ import annotations

from typing import Callable, TypeVar

from ..errors import PluginError

__all__ = ["KINDS", "plugin_kind"]

#: kind -> (entry-point group, base class); filled by :func:`plugin_kind`.
KINDS: dict[str, tuple[str, type]] = {}

T = TypeVar("T", bound=type)


def plugin_kind(kind: str, *, group: str | None = None) -> Callable[[T], T]:
    """Class decorator: declare ``kind`` with the decorated class as its base class.

    Parameters
    ----------
    kind : str
        The kind's name as users type it (``skilltransfer plugins``, ``Registry.get(kind, ...)``).
    group : str, optional
        Entry-point group; defaults to ``skilltransfer.<kind>``.

    Raises
    ------
    PluginError
        If another base class already declared ``kind`` or its group.
    """
    grp = group or f"skilltransfer.{kind}"

    def declare(cls: T) -> T:
        if not kind.isidentifier():
            raise PluginError(f"plugin kind name must be an identifier, got {kind!r}")
        old = KINDS.get(kind)
        if old is not None and (old[0] != grp or old[1].__qualname__ != cls.__qualname__):
            raise PluginError(f"plugin kind {kind!r} is already declared by {old[1].__module__}.{old[1].__qualname__}")
        for k, (g, c) in KINDS.items():
            if g == grp and k != kind:
                raise PluginError(f"entry-point group {grp!r} already belongs to kind {k!r}")
        KINDS[kind] = (grp, cls)
        cls.plugin_kind = kind  # type: ignore[attr-defined]
        return cls

    return declare
