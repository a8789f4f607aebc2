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
    # envs.declarations: the reward terms and body parameters, declared once (plain Python, no environment).
    assert loaded <= {"decentral", "decentral.config", "decentral.errors", "decentral.registries",
                      "decentral.schedule_phases", "envs", "envs.declarations"} | {
        m for m in loaded if m.startswith("decentral.config.")}, loaded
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


def _imported_modules(path: Path) -> set[str]:
    """Every module a file imports, at module level or inside a function (an import in a function body hides a
    dependency as well as one at the top does not)."""
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)  # `from decentral import runners`
    return found


def _imports_into(package: str, other: str) -> list[str]:
    """`file: module` for every import of package `other` (or a module in it) in the files of `package`."""
    folder = REPO / package.replace(".", "/")
    return [f"{path.relative_to(REPO)}: {module}" for path in sorted(folder.rglob("*.py"))
            for module in sorted(_imported_modules(path)) if module == other or module.startswith(other + ".")]


def test_runners_and_evaluation_import_each_other_in_neither_direction():
    # Both build a run through decentral.assembly; decentral.training is where the two meet.
    assert _imports_into("decentral.runners", "decentral.evaluation") == []
    assert _imports_into("decentral.evaluation", "decentral.runners") == []


def test_the_assembly_imports_neither_runners_nor_evaluation():
    for above in ("decentral.runners", "decentral.evaluation", "decentral.training", "decentral.commands"):
        assert _imports_into("decentral.assembly", above) == [], above


def test_the_layer_check_sees_imports_inside_functions(tmp_path):
    module = tmp_path / "hidden.py"
    module.write_text("def f():\n    from decentral.evaluation.rollout import run_episodes\n    import decentral.runners\n")
    assert {"decentral.evaluation.rollout", "decentral.runners"} <= _imported_modules(module)


def test_evaluation_does_not_import_the_ablation_and_statistics_import_neither():
    # The statistics both report with live in one low module (decentral.statistics), so evaluation <-> ablation
    # is one-way: the ablation tables may use evaluation's figures, evaluation never the ablation.
    assert _imports_into("decentral.evaluation", "decentral.ablation") == []
    statistics = {m for m in _imported_modules(REPO / "decentral" / "statistics.py") if m.startswith("decentral")}
    assert statistics == set(), statistics
    loaded = _modules_after_import("decentral.evaluation.standard")
    assert not {m for m in loaded if m.startswith("decentral.ablation")}, loaded
