"""Where numba keeps wbc's compiled kernels on disk, and the check that keeps them current.

numba invalidates a cached kernel when the file that defines it changes, not when a kernel it
calls changes in another file (a documented limitation): the fused ticks call kernels of a
dozen modules, and with a stale cache they ran old callees (commands off by far more than
rounding: an edited solver file failed the fused-tick tests). So the kernels' sources are
hashed together: when the hash differs from the one stamped beside the cache, every cached
wbc kernel is deleted before any is loaded, and the next run compiles them afresh.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: a line that compiles the function below it (the decorators of `wbc.kernels` and numba's)
_COMPILED = re.compile(r"^\s*@[\w.]*(njit|jitable|intrinsic)\w*", re.M)
STAMP = "wbc-kernels.stamp"


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """The package's files that define compiled code, in a fixed order."""
    return sorted(p for p in package.rglob("*.py") if _COMPILED.search(p.read_text()))


def cache_folders(source: Path) -> list[Path]:
    """Where numba caches the functions of ``source``, in numba's order: only under
    ``NUMBA_CACHE_DIR`` when it is set (numba's first locator), else beside the source, else
    the user's cache folder (numba's own sub-folder naming)."""
    try:
        from numba.core.caching import _CacheLocator
        from numba.misc.appdirs import AppDirs
    except ImportError:
        return [source.parent / "__pycache__"]
    sub = _CacheLocator.get_suitable_cache_subpath(str(source))
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return [Path(user) / sub]
    root = AppDirs(appname="numba", appauthor=False).user_cache_dir
    return [source.parent / "__pycache__", Path(root) / sub]


def sources_digest(sources: list[Path], numba_version: str, package: Path = PACKAGE) -> str:
    """One hash of numba's version and every kernel source (path and text)."""
    h = hashlib.sha256(numba_version.encode())
    for path in sources:
        h.update(str(path.relative_to(package)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cached_files(sources: list[Path]) -> list[Path]:
    return [f for source in sources for folder in cache_folders(source) if folder.is_dir()
            for pattern in (f"{source.stem}.*.nbi", f"{source.stem}.*.nbc")
            for f in folder.glob(pattern)]


def invalidate_stale(numba_version: str, package: Path = PACKAGE) -> bool:
    """Delete every cached wbc kernel unless the stamp beside the cache matches the sources;
    stamp the current ones. True when something was deleted. Folders that cannot be written
    are left alone (numba then caches elsewhere or not at all)."""
    sources = kernel_sources(package)
    digest = sources_digest(sources, numba_version, package)
    stamps = [folder / STAMP for folder in cache_folders(package / "__init__.py")]
    if any(p.is_file() and p.read_text().strip() == digest for p in stamps):
        return False
    removed = False
    for f in _cached_files(sources):
        try:
            f.unlink()
            removed = True
        except OSError:
            pass
    for p in stamps:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(digest + "\n")
            break
        except OSError:
            continue
    return removed

