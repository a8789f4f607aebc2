"""One Ctrl-C (SIGINT) stops an ablation, local or on Ray: running runs save a checkpoint, queued ones never start,
and the same command then reuses the finished runs and resumes the interrupted one (a Ray ablation's runs are
continued on the local backend)."""

from __future__ import annotations

import json
import signal

import pytest
from ablation_tiny import logged_iterations, start_cli, wait_for, write_ablation
from conftest import run_cli

ITERATIONS = 12


def interrupt_when(process, condition, what):
    try:
        wait_for(lambda: condition() or process.poll() is not None, what=what)
        assert process.poll() is None, f"the ablation ended before {what}:\n{process.stdout.read()}"
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    return output


def checkpoint_iteration(run_dir) -> int:
    return max(int(p.stem.split("_")[1]) for p in (run_dir / "checkpoints").glob("model_*.pt"))


@pytest.mark.parametrize("backend", ["local", pytest.param("ray", marks=pytest.mark.local_ray)])
def test_one_ctrl_c_stops_the_ablation_and_the_same_command_continues_it(tmp_path, backend, request):
    if backend == "ray":
        pytest.importorskip("ray")
        request.getfixturevalue("one_local_ray")
    spec = write_ablation(tmp_path, iterations=ITERATIONS, seeds=2, jobs=1, variants="  full: {}\n")
    out = tmp_path / "out"
    first, second = out / "full" / "seed_0", out / "full" / "seed_1"
    args = ("ablate", "--config", str(spec), "--out", str(out), "--backend", backend)
    process = start_cli(*args)
    if backend == "local":  # interrupt the first run mid-way: the second must never start
        output = interrupt_when(process, lambda: logged_iterations(first) >= 1, "the first run to train")
        interrupted, never_started = first, second
    else:  # let the first run finish, interrupt the second mid-way
        output = interrupt_when(process, lambda: (first / "done.json").is_file() and logged_iterations(second) >= 1,
                                "the second run to train")
        interrupted, never_started = second, None
    assert process.returncode == 130, output
    assert "stopping: 1 running run(s) save a checkpoint" in output and "interrupted:" in output
    assert not (interrupted / "done.json").exists()
    saved = checkpoint_iteration(interrupted)
    assert 1 <= saved < ITERATIONS
    if never_started is not None:
        assert not never_started.exists() or not (never_started / "train.log").exists()

    # The Ctrl-C needs the ablation in a process of its own; the command that continues it does not. A run folder
    # does not depend on the backend that trained it (the runs are `decentral train` processes either way), so
    # the Ray ablation is continued on the local backend: a second Ray start would double the test's time
    # (tests/e2e/test_ablation_backends.py checks Ray's runs against the local ones).
    again = run_cli(*args[:-1], "local")
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"full seed {1 if backend == 'ray' else 0}: resuming at iteration {saved} of {ITERATIONS}" in again.stdout
    if backend == "ray":
        assert "full seed 0: final return" in again.stdout and "finished earlier, reused" in again.stdout
    for run in (first, second):
        assert json.loads((run / "done.json").read_text())["iterations"] == ITERATIONS
        assert logged_iterations(run) == ITERATIONS
