"""Finding methods: the entry point group ``sphch.methods`` (see pyproject.toml)."""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from .discretization import Method


class MethodError(ValueError):
    """An unknown method, or a scene the method cannot run."""


@cache
def available() -> dict[str, Method]:
    return {ep.name: ep.load() for ep in entry_points(group="sphch.methods")}


def get(name: str) -> Method:
    methods = available()
    if name not in methods:
        raise MethodError(f"--method {name!r}: unknown; available: {', '.join(sorted(methods))}")
    return methods[name]


def check_supported(method: Method, scene) -> None:
    why = method.supports(scene)
    if why:
        raise MethodError(why)
