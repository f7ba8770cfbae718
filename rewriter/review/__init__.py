"""The review page and plots (``rewriter review``, ``simulate --plot``).

matplotlib and pygments are the optional ``review`` extra; nothing here
imports them at import time, so ``rewriter --help`` stays fast, and
:func:`require` says how to install them when they are missing.
"""

from __future__ import annotations

from rewriter.errors import RewriterError

INSTALL = "pip install 'rewriter[review]'  (or: pip install matplotlib pygments)"


class MissingDependency(RewriterError):
    """An optional package the command needs is not installed (exit code 2, like a usage error)."""

    exit_code = 2


def require(what: str, packages: tuple[str, ...] = ("matplotlib", "pygments")) -> None:
    """Raise :class:`MissingDependency` naming the packages ``what`` needs that cannot be imported."""
    missing = []
    for name in packages:
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise MissingDependency(f"{what} needs {' and '.join(missing)}: {INSTALL}")
