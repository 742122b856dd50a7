"""Where the package's shipped data (config/, bags/) lives, in a checkout or an install."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "fuzzy_irl_ros"
_CHECKOUT_ROOT = Path(__file__).resolve().parent.parent


def _roots() -> list[Path]:
    roots = [_CHECKOUT_ROOT]
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots += [Path(p) / "share" / PACKAGE for p in [*prefixes, sys.prefix]]
    return roots


def data_path(*parts: str) -> Path:
    """First existing ``<root>/<parts>`` among the checkout and the install prefixes.

    Falls back to the checkout path (so error messages name a sensible file).
    """
    for root in _roots():
        candidate = root.joinpath(*parts)
        if candidate.exists():
            return candidate
    return _CHECKOUT_ROOT.joinpath(*parts)
