"""Finding methods: the entry point group ``sphch.methods`` (see pyproject.toml).

Methods are loaded on first use, so a broken or missing method module is an error
about that method only, not about every command.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from .discretization import Method


class MethodError(ValueError):
    """An unknown method, or a scene the method cannot run."""


def names() -> list[str]:
    return sorted(ep.name for ep in entry_points(group="sphch.methods"))


@cache
def get(name: str) -> Method:
    eps = {ep.name: ep for ep in entry_points(group="sphch.methods")}
    if name not in eps:
        raise MethodError(f"--method {name!r}: unknown; available: {', '.join(sorted(eps))}")
    try:
        return eps[name].load()
    except ImportError as exc:
        raise MethodError(f"method {name!r} is registered but cannot be loaded: {exc}") from exc


def available() -> dict[str, Method]:
    """Every method that loads."""
    out = {}
    for n in names():
        try:
            out[n] = get(n)
        except MethodError:
            continue
    return out


def check_supported(method: Method, scene) -> None:
    why = method.supports(scene)
    if why:
        raise MethodError(why)
