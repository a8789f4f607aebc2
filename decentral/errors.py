"""One exception type for every mistake a user can make (bad file, bad key, bad value).

The CLI catches `UserError`, prints its message as one line on stderr and exits 2; anything else is a
bug and keeps its traceback.

`run_main` is the one error path of every entry point (the `decentral` CLI, `python -m decentral.pretrained`,
each `benchmarks/*.py` script). Inside it:
- an argparse usage error (an unknown option, a value of the wrong type) is a `UserError` too: one line naming
  the option and the `--help` to read, instead of argparse's usage block;
- the environment switches (`ENVIRONMENT_SWITCHES`) are checked before the command starts: a value outside the
  documented ones is a one-line error naming the variable and the accepted values;
- a failed write to standard output (closed, a full disk, a closed pipe) is a one-line error and exit 2, never a
  silent exit 0 with the output lost.
"""

from __future__ import annotations

import contextlib
import os
import sys


class UserError(Exception):
    """A problem with the user's input: the message names the file, key or value and what was expected."""

    prog: str | None = None
    """The command the error belongs to, when not the entry point's own name (a sub-command's usage error)."""


# -- environment switches -------------------------------------------------------------------------------------

ON_VALUES = ("1", "true", "on", "yes")
OFF_VALUES = ("0", "false", "off", "no")

#: name -> (what it switches, its default when unset or empty). Boolean switches accept exactly ON_VALUES or
#: OFF_VALUES (any case, surrounding spaces ignored); anything else is a one-line error, never a silent default.
ENVIRONMENT_SWITCHES: dict[str, tuple[str, bool]] = {
    "DECENTRAL_FUSED": ("the fused BrainRNN kernel (decentral/brain/fused.py)", True),
}


def switch(name: str) -> bool:
    """The boolean environment switch `name` (one of `ENVIRONMENT_SWITCHES`), or a one-line `UserError`."""
    _, default = ENVIRONMENT_SWITCHES[name]
    text = os.environ.get(name, "").strip().lower()
    if not text:
        return default
    if text in ON_VALUES:
        return True
    if text in OFF_VALUES:
        return False
    raise UserError(f"environment variable {name}={os.environ[name]!r} is not a switch value; expected one of "
                    f"{', '.join(ON_VALUES)} (on) or {', '.join(OFF_VALUES)} (off), or unset")


def check_environment() -> None:
    """Every environment switch has a documented value (called before any command starts)."""
    for name in ENVIRONMENT_SWITCHES:
        switch(name)


# -- standard output ------------------------------------------------------------------------------------------

class StdoutError(UserError):
    """Standard output could not be written (closed, full, a closed pipe)."""


class _CheckedStdout:
    """Standard output whose write failures are `UserError`s (one line, exit 2), not lost output.

    `stream` None: the process was started with standard output closed (`>&-`), where `print` would silently
    write nothing."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def _fail(self, error: OSError | None):
        reason = "it is closed" if error is None else (error.strerror or type(error).__name__)
        raise StdoutError(f"cannot write to standard output ({reason}); the command's output is lost")

    def write(self, text):
        if self._stream is None:
            self._fail(None)
        try:
            return self._stream.write(text)
        except (OSError, ValueError) as error:  # ValueError: a write to a closed file object
            self._fail(error if isinstance(error, OSError) else None)

    def flush(self):
        if self._stream is None:
            return
        try:
            self._stream.flush()
        except (OSError, ValueError) as error:
            self._fail(error if isinstance(error, OSError) else None)

    def __getattr__(self, name):
        if self._stream is None:
            raise AttributeError(name)
        return getattr(self._stream, name)


def _silence_stdout() -> None:
    """After a failed write: point the real standard output at /dev/null, so that the interpreter's own flush at
    exit does not print a second message (`Exception ignored ... BrokenPipeError`)."""
    try:
        if sys.__stdout__ is not None:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.__stdout__.fileno())
            os.close(devnull)
    except (OSError, ValueError):
        pass


@contextlib.contextmanager
def _one_line_usage_errors():
    """argparse's `error` (usage block + message, exit 2) as a `UserError` naming the parser, for the duration."""
    import argparse

    original = argparse.ArgumentParser.error

    def error(self, message):
        problem = UserError(f"{message} (see {self.prog} --help)")
        problem.prog = self.prog
        raise problem

    argparse.ArgumentParser.error = error
    try:
        yield
    finally:
        argparse.ArgumentParser.error = original


def run_main(prog: str, main, argv: list[str] | None = None) -> int:
    """Call a `python -m ...` or script entry point the way the `decentral` CLI calls a sub-command: a
    `UserError` becomes one line on stderr and exit code 2 (`--debug` in argv keeps the traceback), Ctrl-C 130.
    See the module docstring for usage errors, environment switches and standard output."""
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    stdout = sys.stdout
    checked = stdout if isinstance(stdout, _CheckedStdout) else _CheckedStdout(stdout)
    sys.stdout = checked
    try:
        try:
            with _one_line_usage_errors():
                check_environment()
                result = main([a for a in argv if a != "--debug"])
            checked.flush()
        except UserError as error:
            if debug:
                raise
            if isinstance(error, StdoutError):
                _silence_stdout()
            print(f"{error.prog or prog}: error: {' '.join(str(error).splitlines())}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
        except SystemExit as done:  # `sys.exit("message")`, a script's way to refuse its input: a user error too
            if not isinstance(done.code, str) or debug:
                raise
            print(f"{prog}: error: {' '.join(done.code.splitlines())}", file=sys.stderr)
            return 2
    finally:
        sys.stdout = stdout
    return result if isinstance(result, int) else 0
