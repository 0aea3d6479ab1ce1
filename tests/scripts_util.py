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


def refused(call, argv, capsys, code=None) -> str:
    """Run ``call(argv)`` (a script's ``main`` or ``parse``), check that it refuses: it exits with
    argparse's usage status 2 or with a message (``SystemExit(msg)``, status 1), or with exactly
    ``code`` when given, without a traceback, and return that message and what it wrote to stderr,
    for the test to look for the flag and what it accepts."""
    import pytest
    with pytest.raises(SystemExit) as e:
        call(argv)
    got = e.value.code
    err = capsys.readouterr().err
    if code is None:
        assert got == 2 or isinstance(got, str), f"{argv}: exit status {got!r}, expected 2 or a message; {err}"
    else:
        assert got == code, f"{argv}: exit status {got!r}, expected {code}; {err}"
    assert "Traceback" not in err
    # The message on its own first line, as a terminal shows it after what stderr had before.
    return (got + "\n" if isinstance(got, str) else "") + err
