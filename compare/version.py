"""The installed package's version: ``biped --version`` and every results file's
``package_version``."""

from __future__ import annotations

from importlib import metadata


def package_version() -> str:
    """``prismatic-biped``'s installed version, or ``"0+source"`` in a checkout not installed."""
    try:
        return metadata.version("prismatic-biped")
    except metadata.PackageNotFoundError:  # a source checkout
        return "0+source"


__all__ = ["package_version"]
