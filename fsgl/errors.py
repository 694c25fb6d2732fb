"""The one exception type users see: a single line that says what went wrong."""


class FsglError(Exception):
    """A user-facing error. The CLI prints ``fsgl: <message>`` and exits non-zero.

    Raise it with a message that names the offending file, key or option and, where
    possible, what would fix it. Never wrap programming errors in it.
    """
