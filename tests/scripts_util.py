"""Load a file of ``scripts/`` or ``benchmarks/`` as a module (entry points, not a package)."""
from __future__ import annotations

import importlib.util
import pathlib
from types import ModuleType

ROOT = pathlib.Path(__file__).resolve().parents[1]


def load_script(name: str, folder: str = "scripts") -> ModuleType:
    """``load_script("finetune")`` -> ``scripts/finetune.py`` executed as module ``<name>_script``;
    ``folder="benchmarks"`` loads from ``benchmarks/``."""
    spec = importlib.util.spec_from_file_location(f"{name}_script", ROOT / folder / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
