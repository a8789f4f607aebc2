"""One exception type for every mistake a user can make (bad file, bad key, bad value).

The CLI catches `UserError`, prints its message as one line on stderr and exits 2; anything else is a
bug and keeps its traceback.
"""


class UserError(Exception):
    """A problem with the user's input: the message names the file, key or value and what was expected."""
