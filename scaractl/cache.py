"""The user's cache directory for what scaractl builds once and reuses: the LALR parsers.

``$SCARACTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/scaractl``, else ``~/.cache/scaractl``. Where
it cannot be created or written, nothing is cached and everything still works (built anew
in each process).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def cache_dir() -> Path | None:
    """The cache directory, created if needed; None where it cannot be written."""
    root = os.environ.get("SCARACTL_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "scaractl")
    path = Path(root)
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return None
    return path if os.access(path, os.W_OK | os.X_OK) else None


def lalr_parser(text: str, **options):
    """``Lark(text, parser="lalr", **options)``, its tables cached in :func:`cache_dir`
    under a name made of the grammar, the options and lark's version (a changed grammar is a
    new file): building the language's tables costs about 0.3 s, loading them a few ms."""
    import lark

    folder = cache_dir()
    if folder is None:
        return lark.Lark(text, parser="lalr", **options)
    key = hashlib.sha256(repr((text, sorted(options.items()), lark.__version__)).encode())
    return lark.Lark(text, parser="lalr", cache=str(folder / f"lalr-{key.hexdigest()[:24]}.cache"),
                     **options)
