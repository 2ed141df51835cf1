"""Errors a user can fix. The command line prints them as one line, no traceback."""


class UserError(Exception):
    """Bad input or a broken set-up; the message says what is wrong and what to do."""
