"""rosbag2 ``ros2msg`` schemas and type hashes built from installed .msg files.

The schema text follows what rosbag2 (Jazzy) writes into MCAP: the root
type's .msg text verbatim, then every dependency exactly once, depth-first,
dependencies of each type visited in sorted order, each preceded by a newline,
80 ``=`` characters, a newline and ``MSG: pkg/Type`` (no ``/msg/``) and a newline.

Message definitions are parsed by ``rosbags.typesys.get_types_from_msg`` (imported on first use);
no ROS import happens at module import time.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
from pathlib import Path

from .errors import BagTypeNotFoundError

__all__ = [
    "SEPARATOR",
    "normalize_type_name",
    "split_type_name",
    "type_name_of",
    "prefixes",
    "find_interface_file",
    "msg_dependencies",
    "schema_text",
    "definition_hash",
    "type_hash",
    "message_class",
]

SEPARATOR = "=" * 80

_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'geometry_msgs/msg/Pose'`` or ``'geometry_msgs/Pose'`` -> ``('geometry_msgs', 'msg', 'Pose')``."""
    parts = str(type_name).strip().split("/")
    if len(parts) == 2:
        pkg, name = parts
        sub = "msg"
    elif len(parts) == 3:
        pkg, sub, name = parts
    else:
        raise BagTypeNotFoundError(
            str(type_name), f"invalid message type name {type_name!r} (expected pkg/msg/Type)"
        )
    if not (_NAME_RE.match(pkg) and _NAME_RE.match(name) and sub == "msg"):
        raise BagTypeNotFoundError(
            str(type_name), f"invalid message type name {type_name!r} (expected pkg/msg/Type)"
        )
    return pkg, sub, name


def normalize_type_name(type_name) -> str:
    """Canonical ``pkg/msg/Type``; accepts ``pkg/Type`` or a message class/instance."""
    if not isinstance(type_name, str):
        return type_name_of(type_name)
    pkg, sub, name = split_type_name(type_name)
    return f"{pkg}/{sub}/{name}"


def type_name_of(msg_or_class) -> str:
    """``geometry_msgs.msg.PoseStamped`` (class or instance) -> ``'geometry_msgs/msg/PoseStamped'``."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    module = getattr(cls, "__module__", "") or ""
    parts = module.split(".")
    if len(parts) < 2 or parts[1] != "msg":
        raise BagTypeNotFoundError(
            getattr(cls, "__name__", repr(cls)),
            f"{cls!r} is not a ROS 2 message class (module {module!r})",
        )
    return f"{parts[0]}/msg/{cls.__name__}"


def prefixes() -> list[str]:
    """Install prefixes searched: entries of AMENT_PREFIX_PATH, then sys.prefix."""
    out: list[str] = []
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry and entry not in out:
            out.append(entry)
    if sys.prefix not in out:
        out.append(sys.prefix)
    return out


def find_interface_file(type_name: str, ext: str = "msg") -> Path:
    """Path of ``<prefix>/share/<pkg>/msg/<Type>.<ext>``; BagTypeNotFoundError if absent."""
    pkg, sub, name = split_type_name(type_name)
    searched = prefixes()
    for prefix in searched:
        candidate = Path(prefix) / "share" / pkg / sub / f"{name}.{ext}"
        if candidate.is_file():
            return candidate
    raise BagTypeNotFoundError(
        f"{pkg}/{sub}/{name}",
        f"message type {pkg}/{sub}/{name}: no share/{pkg}/{sub}/{name}.{ext} "
        f"under {os.pathsep.join(searched)}",
    )


@functools.lru_cache(maxsize=None)
def _msg_text(canonical: str, prefix_key: tuple[str, ...]) -> str:
    return find_interface_file(canonical, "msg").read_text(encoding="utf-8")


def _read_msg(type_name: str) -> str:
    return _msg_text(normalize_type_name(type_name), tuple(prefixes()))


def msg_dependencies(text: str, type_name: str) -> list[str]:
    """Sorted ``pkg/Type`` names of the message types that the fields of ``type_name``'s .msg text use
    (directly, arrays and sequences included), as parsed by ``rosbags.typesys``."""
    from rosbags.interfaces import Nodetype
    from rosbags.typesys import TypesysError, get_types_from_msg

    canonical = normalize_type_name(type_name)
    try:
        types = get_types_from_msg(text, canonical)
    except TypesysError as exc:
        raise BagTypeNotFoundError(canonical, f"message type {canonical}: cannot parse its .msg text ({exc})") from None
    deps: set[str] = set()
    for _name, (kind, desc) in types[canonical][1]:
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            kind, desc = desc[0]
        if kind == Nodetype.NAME:
            pkg, _sub, name = split_type_name(desc)
            deps.add(f"{pkg}/{name}")
    return sorted(deps)


def schema_text(type_name: str) -> str:
    """The full ``ros2msg`` schema text for ``type_name`` (with all dependencies)."""
    root = normalize_type_name(type_name)
    seen: set[str] = set()
    pieces: list[str] = []

    def visit(type_name: str, text: str) -> None:
        pieces.append(text)
        for dep in msg_dependencies(text, type_name):
            if dep in seen:
                continue
            seen.add(dep)
            pieces.append(f"\n{SEPARATOR}\nMSG: {dep}\n")
            visit(dep, _read_msg(dep))

    visit(root, _read_msg(root))
    return "".join(pieces)


def definition_hash(type_name: str, text: str) -> str:
    """The RIHS01 hash of ``type_name`` as the ``ros2msg`` schema ``text`` (root and dependencies) defines it,
    computed by a ``rosbags`` type store; BagTypeNotFoundError if the text does not parse or is incomplete."""
    from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

    canonical = normalize_type_name(type_name)
    try:
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(text, canonical))
        return store.hash_rihs01(canonical)
    except (TypesysError, KeyError, ValueError, TypeError, IndexError, AttributeError, RecursionError) as exc:
        raise BagTypeNotFoundError(
            canonical, f"message type {canonical}: unusable definition ({type(exc).__name__}: {exc})") from None


@functools.lru_cache(maxsize=None)
def _type_hash(canonical: str, prefix_key: tuple[str, ...]) -> str:
    path = find_interface_file(canonical, "json")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        hashes = data["type_hashes"]
        for entry in hashes:
            if entry.get("type_name") == canonical:
                return str(entry["hash_string"])
        return str(hashes[0]["hash_string"])
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        raise BagTypeNotFoundError(
            canonical, f"message type {canonical}: no type hash in {path} ({exc!r})"
        ) from None


def type_hash(type_name: str) -> str:
    """``RIHS01_...`` hash of ``type_name`` from ``share/<pkg>/msg/<Type>.json``."""
    canonical = normalize_type_name(type_name)
    return _type_hash(canonical, tuple(prefixes()))


@functools.lru_cache(maxsize=None)
def _message_class(canonical: str):
    pkg, sub, name = split_type_name(canonical)
    try:
        module = importlib.import_module(f"{pkg}.{sub}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise BagTypeNotFoundError(
            canonical, f"message type {canonical}: cannot import Python class ({exc})"
        ) from None


def message_class(type_name: str):
    """The Python message class of ``type_name`` (imports ``<pkg>.msg``)."""
    return _message_class(normalize_type_name(type_name))

