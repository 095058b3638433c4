"""Errors the user can fix; the command line prints them as one line and exits with status 1."""


class UserError(Exception):
    """A problem with the user's input (a clip too short, a missing file, a bad option value)."""
