"""The import graph stays layered: config (and the phase arithmetic) import nothing above them."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _modules_after_import(module: str) -> set[str]:
    code = (f"import sys, {module}; print(' '.join(m for m in sys.modules "
            f"if m.split('.')[0] in ('decentral', 'envs', 'torch')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_config_imports_only_the_layers_below_it():
    loaded = _modules_after_import("decentral.config")
    assert loaded <= {"decentral", "decentral.config", "decentral.errors", "decentral.registries",
                      "decentral.schedule_phases"} | {m for m in loaded if m.startswith("decentral.config.")}, loaded
    assert "torch" not in loaded


def test_phase_arithmetic_imports_no_config():
    assert _modules_after_import("decentral.schedule_phases") == {"decentral", "decentral.errors",
                                                                 "decentral.schedule_phases"}


def test_registered_names_come_from_the_owning_modules():
    from decentral.brain.core import ACTIVATIONS
    from decentral.controller.coordination_variants import COORDINATION_VARIANTS
    from decentral.registries import registered_entry, registered_names

    assert registered_names("brain.activation") == ACTIVATIONS
    assert registered_names("brain.coordination") == tuple(COORDINATION_VARIANTS)
    assert registered_entry("brain.controller", "mlp").single_agent
    assert not registered_entry("brain.controller", "decentral").single_agent


def test_the_training_environment_adapter_does_not_import_the_algorithms():
    loaded = _modules_after_import("decentral.adapters.rsl_vec_env")
    assert not {m for m in loaded if m.startswith("decentral.algorithms")}, loaded
    assert "decentral.frozen_actions" in loaded
