"""Start-up: the modules every `decentral` command (and `decentral train` on every run) loads leave scipy
unimported; scipy.stats (0.5-4 s to import) is loaded by decentral.statistics only when an interval or a test is
computed."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _imports(code: str) -> set[str]:
    code += "; import sys; print(' '.join(m for m in sys.modules if m.split('.')[0] == 'scipy'))"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    return set(out.stdout.split())


# decentral.training and decentral.commands.train: what `decentral train` imports before its first iteration
# (the standard evaluation comes in through the rollout and the evaluations during training).
@pytest.mark.parametrize("module", ["decentral.cli", "decentral.commands.train", "decentral.training",
                                    "decentral.evaluation.standard", "decentral.statistics"])
def test_importing_leaves_scipy_unimported(module):
    assert _imports(f"import {module}") == set()


def test_scipy_stats_comes_in_on_first_use():
    loaded = _imports("from decentral.statistics import mean_ci; i = mean_ci([1.0, 2.0, 4.0]); "
                      "assert round(i.low, 4) == -1.4612 and round(i.high, 4) == 6.1279, i")
    assert "scipy.stats" in loaded
