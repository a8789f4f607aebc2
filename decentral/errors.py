"""One exception type for every mistake a user can make (bad file, bad key, bad value).

The CLI catches `UserError`, prints its message as one line on stderr and exits 2; anything else is a
bug and keeps its traceback.
"""


class UserError(Exception):
    """A problem with the user's input: the message names the file, key or value and what was expected."""


def run_main(prog: str, main, argv: list[str] | None = None) -> int:
    """Call a `python -m ...` or script entry point the way the `decentral` CLI calls a sub-command: a
    `UserError` becomes one line on stderr and exit code 2 (`--debug` in argv keeps the traceback), Ctrl-C 130."""
    import sys

    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    try:
        result = main([a for a in argv if a != "--debug"])
    except UserError as error:
        if debug:
            raise
        print(f"{prog}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    return result if isinstance(result, int) else 0
