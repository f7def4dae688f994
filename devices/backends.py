"""Backend registries: every device role picks its backend by the config's ``backend:`` name."""

from __future__ import annotations

from collections.abc import Callable

from runtime.bus import Bus
from runtime.role import RoleContext

Backend = Callable[[RoleContext, Bus], int]


class BackendError(Exception):
    """A backend that cannot run (unknown name, missing optional SDK, device not found)."""


def pick(role: str, registry: dict[str, Backend], name: str) -> Backend:
    """The backend called ``name``; a wrong name lists the valid ones."""
    try:
        return registry[name]
    except KeyError:
        raise BackendError(
            f"{role}: unknown backend {name!r}; available: {', '.join(sorted(registry))}"
        ) from None
