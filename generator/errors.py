"""The errors a user can fix, one module that every layer imports (and that imports nothing):
each is reported by the command line as one sentence with exit status 2."""


class ModelError(ValueError):
    """A model that cannot be used; the message says what is wrong and how to fix it."""


class UsageError(Exception):
    """Input the user can fix; reported as one sentence with exit status 2."""
