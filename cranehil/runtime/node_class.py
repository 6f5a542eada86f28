"""A node class named `package.module:Class`, imported: how a team's own node (its controller) takes the place of
cranehil's in a run, in process or as its own process, with the same `Node` interface."""

from __future__ import annotations

import importlib

from .node import Node


def node_class(ref: str) -> type[Node]:
    """The `Node` subclass `ref` names (`package.module:Class`); ValueError saying what is wrong otherwise."""
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"{ref!r} must name a class as package.module:Class")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:   # whatever the module does wrong at import is the user's to see
        raise ValueError(f"{ref!r}: cannot import {module_name} ({type(exc).__name__}: {exc})") from None
    found = getattr(module, attr, None)
    if not (isinstance(found, type) and issubclass(found, Node)):
        raise ValueError(f"{ref!r}: {module_name} has no Node subclass named {attr}")
    return found
