"""The benchmark scripts are files, not modules of the package: tests load one by its path.

(A helper module, not a conftest.py: a second conftest would shadow `from conftest import ...` in other tests.)
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def benchmark_script(name: str):
    """The module of `benchmarks/<name>.py`, loaded afresh."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
