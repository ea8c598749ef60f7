"""One cache for the controller design: in memory per process, on disk across processes.

The design (python-control, a numerical search and an identification run of the nonlinear
plant) takes seconds, and five nodes of the graph need it (the three layers, the executive and
the looping node). :func:`cached_design` computes it once per *content*: the key is a hash of
the full vehicle parameters, the design targets, the source of every module the design depends
on (``quad_control/core`` and ``quad_plant/core``, recursively) and the versions of numpy, scipy
and python-control. Equal parameter sets share an entry (the key never uses ``id()``); a change
of any field, target, source line or library version derives the design again.

Several processes that start at once (the graph's nodes configuring in parallel) compute it
once: the first takes a file lock on the entry, the others wait for it and then load its result.

Where the disk cache lives: ``$QUAD_CACHE_DIR`` if set, else ``$VIRTUAL_ENV/quad_cache``, else
``~/.cache/quad_fbw``. A cache file that cannot be read (truncated, from another version) is
ignored and rewritten; a directory that cannot be written only costs the speed-up.

Pure Python (stdlib + the design modules); never imports ROS.
"""
from __future__ import annotations

import hashlib
from importlib import metadata
import os
from pathlib import Path
import pickle
from typing import Any, Callable, Dict, Optional

from quad_plant.core.file_lock import file_lock

__all__ = ['cache_dir', 'cached', 'cached_design', 'design_key', 'is_cached', 'source_digest']

_MEMORY: Dict[str, Any] = {}
_SOURCE_DIGEST: Optional[str] = None
_LIBS = ('numpy', 'scipy', 'control', 'numba')


def cache_dir() -> Path:
    """The folder of the on-disk design cache (see the module docstring)."""
    base = os.environ.get('QUAD_CACHE_DIR')
    if base:
        return Path(base)
    venv = os.environ.get('VIRTUAL_ENV')
    if venv:
        return Path(venv) / 'quad_cache'
    return Path.home() / '.cache' / 'quad_fbw'


def source_digest() -> str:
    """sha256 over the source of quad_control.core and quad_plant.core (recursive, sorted)."""
    global _SOURCE_DIGEST
    if _SOURCE_DIGEST is None:
        import quad_control.core as ctl_core   # noqa: PLC0415
        import quad_plant.core as plant_core   # noqa: PLC0415
        h = hashlib.sha256()
        for pkg in (ctl_core, plant_core):
            root = Path(pkg.__file__).parent
            for f in sorted(root.rglob('*.py')):
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
        for lib in _LIBS:
            try:
                h.update(f'{lib}={metadata.version(lib)}'.encode())
            except metadata.PackageNotFoundError:
                h.update(f'{lib}=none'.encode())
        _SOURCE_DIGEST = h.hexdigest()
    return _SOURCE_DIGEST


def design_key(params: Any, targets: Any = None, kind: str = 'design') -> str:
    """Content key of one cache entry: kind, parameters, targets, sources, library versions.

    ``repr`` of the frozen parameter dataclasses lists every field with its exact float repr, so
    two equal parameter sets give the same key and any changed field gives another.
    """
    h = hashlib.sha256()
    h.update(kind.encode())
    h.update(repr(params).encode())
    h.update(repr(targets).encode())
    h.update(source_digest().encode())
    return h.hexdigest()[:32]


def _load(path: Path) -> Any:
    try:
        with open(path, 'rb') as f:
            return pickle.load(f)
    except Exception:  # noqa: BLE001 - missing, truncated or incompatible: derive again
        return None


def _store(path: Path, value: Any) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f'.{os.getpid()}.tmp')
        with open(tmp, 'wb') as f:
            pickle.dump(value, f)
        os.replace(tmp, path)
    except OSError:
        pass


def cached(kind: str, params: Any, targets: Any, compute: Callable[[], Any],
           on_compute: Optional[Callable[[], None]] = None) -> Any:
    """The value of ``compute()`` for (kind, params, targets), from memory, disk or computed.

    Args:
        kind: name of the entry family (``'design'``, ...).
        params, targets: what the value depends on (besides the sources, always in the key).
        compute: derives the value (called at most once across processes per key).
        on_compute: called just before computing (a node reports "designing ...").
    """
    key = design_key(params, targets, kind)
    if key in _MEMORY:
        return _MEMORY[key]
    path = cache_dir() / f'{kind}_{key}.pkl'
    value = _load(path)
    if value is None:
        with file_lock(path.with_suffix('.lock')):
            value = _load(path)     # another process may have derived it while we waited
            if value is None:
                if on_compute is not None:
                    on_compute()
                value = compute()
                _store(path, value)
    _MEMORY[key] = value
    return value


def cached_design(params: Any, targets: Any = None,
                  on_compute: Optional[Callable[[], None]] = None) -> Any:
    """:func:`quad_control.core.design.design_controllers` of ``params``, cached (see above).

    Args:
        params: VehicleParams.
        targets: DesignTargets (None: the defaults).
        on_compute: called once if the design has to be derived (not found in any cache).
    """
    from quad_control.core.design import DesignTargets, design_controllers  # noqa: PLC0415
    tg = targets if targets is not None else DesignTargets()
    return cached('design', params, tg, lambda: design_controllers(params, tg), on_compute)


def is_cached(params: Any, targets: Any = None) -> bool:
    """True when the design of ``params`` is in memory or on disk (no computation)."""
    from quad_control.core.design import DesignTargets  # noqa: PLC0415
    tg = targets if targets is not None else DesignTargets()
    key = design_key(params, tg, 'design')
    return key in _MEMORY or (cache_dir() / f'design_{key}.pkl').exists()
