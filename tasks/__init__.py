"""MJX task models: the six bimanual tasks of the paper as MuJoCo scenes.

``get_task(name)`` returns a :class:`tasks.base.Task`; ``TASKS`` lists the names.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # a task's module is imported on first use
    from tasks.base import Task

TASKS = ("open_bottle", "close_laptop", "insert_roll", "close_zipper", "stir", "cut")
_CLASSES = {"open_bottle": "OpenBottle", "close_laptop": "CloseLaptop", "insert_roll": "InsertRoll",
            "close_zipper": "CloseZipper", "stir": "Stir", "cut": "Cut"}
_cache: dict = {}


def available_tasks() -> tuple[str, ...]:
    """Tasks whose modules exist in this checkout."""
    out = []
    for n in TASKS:
        try:
            importlib.import_module(f"tasks.{n}")
            out.append(n)
        except ModuleNotFoundError:
            pass
    return tuple(out)


def get_task(name: str) -> Task:
    """The task called ``name``; raises ``ValueError`` listing the accepted names."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; accepted: {', '.join(TASKS)}")
    if name not in _cache:
        mod = importlib.import_module(f"tasks.{name}")
        _cache[name] = getattr(mod, _CLASSES[name])()
    return _cache[name]
