"""Errors raised for bad user input.

Every problem a user can fix (a missing file, a wrong key, an impossible parameter) is raised as an
:class:`InputError` whose message is a single line naming the file or field; the CLI prints it and exits 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: the message is one line that names what is wrong and where."""

    def __init__(self, message: str):
        super().__init__(" ".join(message.split()))
