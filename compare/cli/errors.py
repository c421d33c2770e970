"""The ``biped`` command's user error: one line on standard error, exit status 2."""


class CommandError(Exception):
    """A user error: printed as one line, exit status 2."""


__all__ = ["CommandError"]
