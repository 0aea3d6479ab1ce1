"""Shared test set-up: JAX's persistent compilation cache (MJX compiles are slow on a
CPU; reruns reuse them) and the path to ../shared (tests that need it skip without it)."""
from __future__ import annotations

import os
import pathlib

import pytest

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
import jax  # noqa: E402

_CACHE = os.environ.get("SCREWJAX_CACHE", str(pathlib.Path.home() / ".cache" / "screwjax" / "jax"))
pathlib.Path(_CACHE).mkdir(parents=True, exist_ok=True)
jax.config.update("jax_compilation_cache_dir", _CACHE)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> pathlib.Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is not present")
    return SHARED
