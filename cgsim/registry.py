"""One register/lookup style for what a config names: providers, predictors, generators.

A :class:`Registry` maps a name to a factory (or any value). ``get`` raises a
:class:`~cgsim.errors.ConfigError` that names the unknown name and lists the known ones, so every
kind of thing a preset names fails the same way::

    PROVIDERS: Registry[ProviderFactory] = Registry("provider", plugins=("pkg.module",))
    PROVIDERS.register("cn", ContextNeutralProvider)
    factory = PROVIDERS.get("cn")

``plugins`` are modules imported before a name is looked up or listed, each registering its own
entries (the cg provider loads the map predictors: it is imported only when asked for). With
``import_paths`` a ``"package.module:attr"`` reference is imported instead of looked up, for a
factory of one's own that is not registered.
"""

from __future__ import annotations

import importlib
from typing import Any, Generic, TypeVar

from cgsim.errors import ConfigError

T = TypeVar("T")


def import_attribute(reference: str) -> Any:
    """The object a ``"package.module:attr"`` reference names (ImportError or AttributeError)."""
    module_name, _, attr = reference.partition(":")
    return getattr(importlib.import_module(module_name), attr)


class Registry(Generic[T]):
    """Names -> factories of one kind (``kind`` names it in messages: "provider")."""

    def __init__(
        self, kind: str, *, plugins: tuple[str, ...] = (), import_paths: bool = False
    ) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}
        self._plugins = plugins
        self._plugins_loaded = not plugins
        self._import_paths = import_paths

    def register(self, name: str, factory: T) -> T:
        """Make ``factory`` available as ``name`` (registering a name again replaces it)."""
        if not name or not isinstance(name, str):
            raise ValueError(f"{self.kind} registry: a name must be a non-empty string")
        self._entries[name] = factory
        return factory

    def names(self) -> list[str]:
        """Registered names, in the order they were registered."""
        self._load_plugins()
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        if isinstance(name, str) and name not in self._entries:
            self._load_plugins()
        return name in self._entries

    def get(self, name: str, where: str = "") -> T:
        """The factory registered as ``name`` (or imported, for a ``module:attr`` reference where
        the registry allows it); anything else is a ConfigError prefixed with ``where``."""
        prefix = f"{where}: " if where else ""
        if name in self:
            return self._entries[name]
        if self._import_paths and ":" in name:
            try:
                return import_attribute(name)
            except (ImportError, AttributeError) as exc:
                raise ConfigError(
                    f"{prefix}{self.kind} {name!r} cannot be imported ({exc})"
                ) from exc
        hint = " (or 'module:factory')" if self._import_paths else ""
        raise ConfigError(f"{prefix}unknown {self.kind} {name!r}; known: {self.names()}{hint}")

    def _load_plugins(self) -> None:
        if self._plugins_loaded:
            return
        self._plugins_loaded = True  # before importing: a plugin's own lookups must not recurse
        try:
            for module in self._plugins:
                importlib.import_module(module)
        except BaseException:
            self._plugins_loaded = False  # the next lookup tries again (and raises again)
            raise


__all__ = ["Registry", "import_attribute"]
