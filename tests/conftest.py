"""Shared test set-up: one torch thread, the markers, the path to ../shared data, the CLI helpers and the tiny
training settings every test that trains uses.

- `run_cli(...)` runs `decentral ...` in this process (`decentral.cli.main`) and returns its exit code and
  output: most CLI tests check what a command prints and writes, which needs no new interpreter (each one
  imports torch for seconds). `run_cli_subprocess(...)` is for tests whose point is the process boundary
  (signals, kill -9, the run-folder lock between two processes, Ray).
- `TINY` is the `--set` list of a tiny training run (4 envs x 16 steps, one epoch, 60-step episodes, no export,
  no evaluation during training); tests that need export or evaluation turn them on.
- `tiny_run` is one such run, trained once per session, for the tests that only read a run (copy it first to
  change it).
- `make test` runs the suite on two pytest-xdist workers (`-n 2 --dist loadgroup --no-loadscope-reorder`): the
  slowest tests are collected first (`SLOWEST_FIRST`), the tests of a module that share a module-scoped fixture
  form one `xdist_group` (one worker sets it up once), and `one_local_ray` keeps two local Rays from starting at
  once (its tests form one group too, so that no worker waits at the lock). Session fixtures (`tiny_run`) are set
  up once per worker.
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"

TINY = ["--set", "env.num_envs=4", "--set", "ppo.num_steps_per_env=16", "--set", "ppo.num_mini_batches=2",
        "--set", "ppo.num_learning_epochs=1", "--set", "run.progress=false", "--set", "env.max_cycles=60",
        "--set", "run.export=false", "--set", "run.eval_interval=0"]
"""A tiny training run's overrides (append `--set run.iterations=N` and what the test needs)."""


@dataclass
class CliResult:
    """What a `decentral` command gave: exit code and output, as `subprocess.CompletedProcess` names them."""

    returncode: int
    stdout: str
    stderr: str


@contextlib.contextmanager
def _environment(env: dict | None):
    saved = {key: os.environ.get(key) for key in env or {}}
    os.environ.update(env or {})
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def run_cli(*args: str, env: dict | None = None, cwd: Path = REPO) -> CliResult:
    """`decentral ARGS` in this process (relative paths against `cwd`, the repository by default)."""
    from decentral.cli import main

    out, err = io.StringIO(), io.StringIO()
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        with _environment(env), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exit_:  # argparse's usage errors
                code = exit_.code if isinstance(exit_.code, int) else 1
    finally:
        os.chdir(previous)
    return CliResult(code, out.getvalue(), err.getvalue())


def run_cli_subprocess(*args: str, env: dict | None = None, cwd: Path = REPO, timeout: float = 600,
                       **kwargs) -> subprocess.CompletedProcess:
    """`decentral ARGS` in a new interpreter: for tests about the process boundary."""
    return subprocess.run([sys.executable, "-m", "decentral.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=None if env is None else {**os.environ, **env}, **kwargs)


def one_line_error(result) -> str:
    """The single stderr line of a command that failed with exit 2 (a `UserError`), no traceback."""
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr and result.stderr.strip().count("\n") == 0, result.stderr
    return result.stderr.strip()


#: The fixtures that train a run (`training_fixture` registers them): a test that uses one is end-to-end.
TRAINING_FIXTURES: set[str] = set()


def training_fixture(*args, **kwargs):
    """`pytest.fixture` for a fixture that trains a run: a test that uses it (directly or through another fixture)
    is end-to-end wherever it lives. Fixtures of the modules in tests/e2e/ need not say so."""
    def register(function):
        TRAINING_FIXTURES.add(function.__name__)
        return pytest.fixture(*args, **kwargs)(function)

    return register


@training_fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """A 2-iteration default run (hips first, then all), checkpoints 1 and 2, evaluated after each iteration
    (so it has best.pt and the eval columns) and exported. Shared: copy it before changing it."""
    run_dir = tmp_path_factory.mktemp("tiny") / "run"
    result = run_cli("train", "--config", "configs/default.yaml", "--run-dir", run_dir, *TINY,
                     "--set", "run.iterations=2", "--set", "run.save_interval=1", "--set", "run.export=true",
                     "--set", "run.eval_interval=1", "--set", "run.eval_episodes=1",
                     "--set", "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_iteration: 1, learn: [all]}]")
    assert result.returncode == 0, result.stderr
    return run_dir


@pytest.fixture
def one_local_ray():
    """Held while a test's `decentral ablate --backend ray` runs: one local Ray at a time on this machine (two
    xdist workers, or two suites, would otherwise start two that share /tmp/ray and each claim the cores)."""
    with open(Path(tempfile.gettempdir()) / f"decentral-tests-ray-{os.getuid()}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run the full (slow) learning checks")


def pytest_configure(config):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


#: Where the end-to-end tests live (`e2e`: they train, start `decentral` processes or run many evaluation episodes);
#: the tests laid out like the package (tests/brain/, tests/envs/, ...) are the fast ones. A fast module's test
#: that uses a training fixture (`TRAINING_FIXTURES`) is end-to-end too.
E2E_FOLDER = Path(__file__).resolve().parent / "e2e"


#: The slowest tests and modules, slowest first (measured with --durations; a module counts its module-scoped
#: fixture): collected first, because xdist hands tests out in collection order and one long test collected last
#: would run alone at the end. A module moves whole, so its module-scoped fixtures are still set up once.
SLOWEST_FIRST = (
    "tests/e2e/test_ablation_interrupt.py::test_one_ctrl_c_stops_the_ablation_and_the_same_command_continues_it[ray]",
    "tests/e2e/test_ablation_backends.py",  # one xdist group: its local ablation, the Ray run beside it
    "tests/e2e/test_ablation_interrupt.py",
    "tests/e2e/test_learning.py",
    "tests/e2e/test_cloning.py",
    "tests/e2e/test_robustness.py",
    "tests/e2e/test_ablation_keep_runs.py",
    "tests/e2e/test_init_scaled.py",
    "tests/e2e/test_evaluate_ablate.py",
    "tests/e2e/test_train_cli.py",
    "tests/e2e/test_inspect.py",
    "tests/test_docs.py",
    "tests/e2e/test_render.py",
    "tests/e2e/test_run_folders.py",
    "tests/e2e/test_training_evaluation.py",
    "tests/e2e/test_frozen_reference_actions.py",
    "tests/e2e/test_resume.py",
    "tests/evaluation/test_gait.py",
    "tests/e2e/test_mirror.py",
)


#: The xdist group of the tests that hold `one_local_ray`; it is also the group of that module's shared fixture.
RAY_GROUP = "tests/e2e/test_ablation_backends.py"


def _slowness_rank(nodeid: str) -> int:
    for rank, prefix in enumerate(SLOWEST_FIRST):
        if nodeid == prefix or nodeid.startswith(prefix + "::"):
            return rank
    return len(SLOWEST_FIRST)


def _uses_a_module_fixture(item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(defs[-1].scope == "module" for defs in info.name2fixturedefs.values())


def pytest_collection_modifyitems(config, items):
    # `make test-fast` (--ignore=tests/e2e -m "not e2e and not slow and not ray") leaves out what trains or starts
    # processes.
    for item in items:
        if E2E_FOLDER in Path(item.path).resolve().parents or TRAINING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.e2e)
        if "ray" in re.split(r"[_\[\]-]", item.name):  # test_..._ray_... or a [ray] parameter
            item.add_marker(pytest.mark.ray)
        module_path = item.nodeid.split("::", 1)[0]
        if (item.get_closest_marker("local_ray") or "one_local_ray" in getattr(item, "fixturenames", ())
                or module_path == RAY_GROUP):
            # The tests that start a local Ray wait for one another (`one_local_ray`): on one worker they run in
            # turn, where on two one worker would sit idle at the lock (31 s of a 313 s suite).
            item.add_marker(pytest.mark.xdist_group(RAY_GROUP))
        elif _uses_a_module_fixture(item):  # one xdist worker sets it up, and the tests see each other's writes
            item.add_marker(pytest.mark.xdist_group(module_path))
    items.sort(key=lambda item: _slowness_rank(item.nodeid))  # stable: the rest keep their order
    if config.getoption("--runslow"):
        return
    skip_slow = pytest.mark.skip(reason="slow learning check: run with --runslow (CI runs the short version)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@pytest.fixture
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"third-party data folder {SHARED} is absent")
    return SHARED


@pytest.fixture
def real_excerpt(shared_dir):
    """Adjacency (rows = presynaptic, bodyId order), motor flags and transmitters of the real 143-neuron excerpt."""
    from decentral.connectome import load_connectome

    connectome = load_connectome(shared_dir / "connectome" / "manc_t1l_standard_leg")
    neurons = connectome.neurons.sort_values("bodyId")
    ids = neurons["bodyId"].to_numpy()
    return connectome.adjacency(ids), neurons["is_motor"].to_numpy(bool), neurons["transmitter"].tolist()
