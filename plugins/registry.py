"""A name -> class registry with entry-point discovery for third-party plugins."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterator
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

T = TypeVar("T")


def takes_keyword(cls: type[Any], name: str) -> bool:
    """Does the plugin class's constructor name ``name`` among its own parameters (not only
    through ``**params``, which holds the fitted ones), e.g. ``hover_thrust_n``?"""
    return name in inspect.signature(cls.__init__).parameters


class UnknownPluginError(KeyError):
    """Raised when a plugin name is not registered; the message lists the valid names."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0])


class Registry(Generic[T]):
    """Plugins of one kind, looked up by name.

    ``builtin_module`` is imported on first lookup so that the built-in plugins register
    themselves; ``entry_point_group`` is then scanned for third-party ones.
    """

    def __init__(self, kind: str, builtin_module: str, entry_point_group: str) -> None:
        self.kind = kind
        self._builtin_module = builtin_module
        self._group = entry_point_group
        self._items: dict[str, type[T]] = {}
        self._loaded = False

    def register(self, name: str) -> Callable[[type[T]], type[T]]:
        """Class decorator: ``@REGISTRY.register("name")``."""

        def decorate(cls: type[T]) -> type[T]:
            if name in self._items and self._items[name] is not cls:
                raise ValueError(f"{self.kind} plugin {name!r} is registered twice")
            self._items[name] = cls
            cls.plugin_name = name  # type: ignore[attr-defined]
            return cls

        return decorate

    def _load(self) -> None:
        if self._loaded:
            return
        import_module(self._builtin_module)
        for ep in entry_points(group=self._group):
            if ep.name not in self._items:
                self._items[ep.name] = ep.load()
        self._loaded = True  # only once everything imported: an interrupted load is retried

    def __getitem__(self, name: str) -> type[T]:
        self._load()
        try:
            return self._items[name]
        except KeyError:
            raise UnknownPluginError(
                f"unknown {self.kind} {name!r}; choose one of: {', '.join(self.names())}"
            ) from None

    def create(self, name: str, **params: Any) -> T:
        """Instantiate the plugin ``name`` with keyword parameters."""
        return self[name](**params)

    def names(self) -> list[str]:
        self._load()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        self._load()
        return len(self._items)
