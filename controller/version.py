"""The installed servotween's version (read from the package's metadata when asked: importing the metadata
machinery costs a twentieth of a second, which a command that does not print it should not pay)."""

from __future__ import annotations


def version() -> str:
    """The installed distribution's version, e.g. ``0.1.0``; ``unknown (not installed)`` from a bare source
    tree."""
    import importlib.metadata

    try:
        return importlib.metadata.version("servotween")
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"
