"""A cache folder's compiled kernels as one zip, for a process that would compile them again.

A Dask worker on a fresh node, or any worker process with an empty cache, compiles
the renderer and every sampler of a study before its first task (minutes on 2
cores); the client has usually rendered already and holds them.  Since kernels
are filed by package and module rather than by path (:mod:`.cache_locator`), the
client's files serve a worker with the same sources (the cluster checks the
fingerprint first) wherever its checkout lies.  Numba still decides what loads:
an index entry is used only for the same Numba version, the same file contents
and the same CPU (name and features), so a worker on another CPU compiles as
before.  This module does not import Numba.
"""
from __future__ import annotations

import io
import os
import zipfile

LIMIT_BYTES = 64 << 20            # a bigger bundle is not sent (the workers compile instead)


def _package_files(folder, package):
    """(path, name in the zip) of ``package``'s kernels in the cache ``folder``: the
    ``pkg-<package>.*`` folders and the generated sampler entries of that package."""
    entries = f"entries_{package.replace('.', '_')}_"
    for top in sorted(os.listdir(folder)):
        full = os.path.join(folder, top)
        if not os.path.isdir(full):
            continue
        mine = top == f"pkg-{package}" or top.startswith(f"pkg-{package}.")
        generated = top == "sampler-entries" or top.startswith("cache-sampler-entries")
        if not (mine or generated):
            continue
        for root, _dirs, files in os.walk(full):
            for name in sorted(files):
                if name.endswith(".tmp") or (generated and not name.startswith(entries)):
                    continue
                path = os.path.join(root, name)
                yield path, os.path.relpath(path, folder).replace(os.sep, "/")


def pack(folder: str, package: str = "tracer", limit: int = LIMIT_BYTES) -> bytes | None:
    """The kernels of ``package`` in the cache ``folder`` as zip bytes, or None when there
    are none, the folder cannot be read, or they exceed ``limit`` bytes."""
    buffer = io.BytesIO()
    count = 0
    try:
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for path, name in _package_files(folder, package):
                zf.write(path, name)
                count += 1
                if buffer.tell() > limit:
                    return None
    except OSError:
        return None
    data = buffer.getvalue()
    return data if count and len(data) <= limit else None


def unpack(data: bytes, folder: str) -> int:
    """Write the bundle's files into the cache ``folder``; files already there are kept
    (they are this folder's own, for the same sources).  Each file is written whole
    (a temporary name, then renamed), so a process loading meanwhile never reads half of
    one.  Returns how many files were written."""
    written = 0
    root = os.path.realpath(folder)
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for name in zf.namelist():
            dest = os.path.realpath(os.path.join(root, *name.split("/")))
            if not dest.startswith(root + os.sep):
                raise ValueError(f"kernel bundle: member {name!r} lies outside the cache folder")
            if os.path.exists(dest):
                continue
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            tmp = f"{dest}.{os.getpid()}.tmp"
            with open(tmp, "wb") as fh:
                fh.write(zf.read(name))
            os.replace(tmp, dest)
            written += 1
    return written
