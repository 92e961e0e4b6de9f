"""The built-in scenarios: ``list()`` and ``show(name)``, as ``tdadp scenario list/show``."""

from __future__ import annotations

from typing import Any, List, Tuple

from ._tdadp import Scenario, preset_list, preset_show

__all__ = ["Scenario", "list", "show", "load"]


def list() -> List[Tuple[str, str]]:  # noqa: A001 - mirrors `tdadp scenario list`
    """Every built-in preset as (name, one-line summary)."""
    return preset_list()


def show(name: str) -> str:
    """A preset's TOML, to copy and edit (``Scenario.from_toml`` reads it back)."""
    return preset_show(name)


def load(source: Any, **overrides: Any) -> Scenario:
    """A :class:`Scenario` from a preset name, a path or a dict, with dotted-key overrides
    given as keyword arguments with ``__`` for dots (``plant__soil__k_rc=0.2``)."""
    o = {k.replace("__", "."): v for k, v in overrides.items()}
    return Scenario(source, overrides=o or None)
