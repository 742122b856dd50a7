"""Exceptions raised by :mod:`fuzzy_irl_ros.bagio`.

Every error is a :class:`BagError` whose ``str()`` is one line naming the
file (or the message type) concerned.
"""

from __future__ import annotations

import os

__all__ = [
    "BagError",
    "BagNotFoundError",
    "BagEmptyError",
    "BagFormatError",
    "BagProfileError",
    "BagSchemaError",
    "BagTypeNotFoundError",
    "BagDeserializeError",
    "BagWriteError",
]


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class BagError(Exception):
    """Base class of all bag errors. ``path`` is the file concerned (or None)."""

    def __init__(self, path: "str | os.PathLike[str] | None", message: str):
        self.path = None if path is None else os.fspath(path)
        self.reason = _one_line(message)
        text = self.reason if self.path is None else f"{self.path}: {self.reason}"
        super().__init__(text)


class BagNotFoundError(BagError):
    """The bag path (directory, .mcap file, or a file listed in metadata.yaml) does not exist."""


class BagEmptyError(BagError):
    """The .mcap file is empty (0 bytes), or a bag directory has no .mcap file."""


class BagFormatError(BagError):
    """Not an MCAP file, or a corrupt one (bad magic, bad record, bad metadata.yaml)."""


class BagProfileError(BagFormatError):
    """The MCAP header profile is not ``ros2``."""


class BagSchemaError(BagError):
    """A topic is missing, or its type does not match the expected one."""

    def __init__(self, path, message, *, topic=None, expected=None, found=None):
        self.topic = topic
        self.expected = expected
        self.found = found
        super().__init__(path, message)


class BagTypeNotFoundError(BagSchemaError):
    """A message type's definition (.msg) or Python class cannot be found."""

    def __init__(self, type_name: str, message: str, path=None):
        self.type_name = type_name
        super().__init__(path, message, expected=type_name)


class BagDeserializeError(BagError):
    """A message's CDR bytes fail to deserialize into its message class."""


class BagWriteError(BagError):
    """Misuse of the writer (closed bag, unknown topic, conflicting type, existing path)."""
