"""Image files: linear float32 RGB OpenEXR (with the render parameters as header
attributes) and an 8-bit sRGB PNG preview."""
from __future__ import annotations

import contextlib
import functools
import io
import os
import signal
import tempfile
import threading
from pathlib import Path

import numpy as np

_STANDARD_KEYS = {"channels", "compression", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
                  "screenWindowCenter", "screenWindowWidth", "type"}


def write_exr(path, image, params=None):
    """Write ``image`` (H, W, 3) as a float32 RGB OpenEXR file (ZIP compressed).

    ``params`` (dict) are stored as header attributes: strings, ints and floats
    as they are, anything else as its ``str``.  The name must end in ``.exr``.
    Written atomically (:func:`atomic_output`): readers and concurrent writers
    only ever see a complete file.
    """
    import OpenEXR
    path = Path(path)
    check_suffix(path, ".exr")
    img = np.ascontiguousarray(np.asarray(image, dtype=np.float32))
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"write_exr: expected an (H, W, 3) image, got shape {img.shape}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for key, value in (params or {}).items():
        header[str(key)] = _header_value(value)
    with atomic_output(path) as tmp:
        with OpenEXR.File(header, {"RGB": img}) as f:
            f.write(tmp)
    return path


def _header_value(value):
    if value is None:
        return "none"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, np.integer):
        value = int(value)
    elif isinstance(value, np.floating):
        value = float(value)
    elif not isinstance(value, (str, int, float)):
        return str(value)
    if isinstance(value, int) and not -2**31 <= value < 2**31:
        return str(value)
    return value


def check_suffix(path, suffix, flag=None):
    """Refuse a file name that does not end in ``suffix`` (case-insensitive)."""
    name = os.fspath(path)
    if not name.lower().endswith(suffix):
        what = f"{flag} {name}" if flag else name
        raise ValueError(f"{what}: the file name must end in {suffix}")


def check_output_path(path, suffix, flag="-o"):
    """Check before any work that ``path`` can be written: name ends in ``suffix``,
    not a folder, its folder exists or can be created and accepts a new file.
    Raises ValueError with one line naming ``flag`` and the path."""
    check_suffix(path, suffix, flag)
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} {path}: is a folder")
    folder = path.parent if str(path.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".probe", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot write in folder {str(folder)!r} "
                         f"({exc.strerror or exc})") from None
    return path


class WriteError(OSError):
    """A file could not be written (full disk, quota, permissions): the message names it."""


def printable_path(path):
    """A path as text any stream can print (undecodable bytes as U+FFFD)."""
    return os.fsencode(str(path)).decode("utf-8", "replace")


class _Terminated(BaseException):
    """SIGTERM arrived while a file was being written."""


def _raise_terminated(signum, frame):
    raise _Terminated


@contextlib.contextmanager
def _sigterm_unwinds():
    # SIGTERM's default action kills the process at once, without ``finally``.  While a
    # file is written (main thread, default handler) SIGTERM unwinds instead -- removing
    # the temporary file -- and is then delivered again with its default action.
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    except _Terminated:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        raise
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def atomic_output(path):
    """Yield the name of a new, unique temporary file next to ``path``; when the
    block ends normally it is flushed to disk (fsync) and renamed onto ``path``
    (``os.replace``, atomic).  On any exception -- KeyboardInterrupt and SIGTERM
    included -- the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    with _sigterm_unwinds():
        try:
            fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=folder)
        except OSError as exc:
            raise WriteError(f"{printable_path(path)}: cannot write: {exc.strerror or exc}") from None
        try:
            if hasattr(os, "fchmod"):
                os.fchmod(fd, _new_file_mode())
            os.close(fd)
            yield tmp
            _fsync(tmp)
            os.replace(tmp, path)
        except (OSError, RuntimeError) as exc:
            # a full disk, a quota, a file-size limit: one line naming the file (OpenEXR reports
            # them as RuntimeError), the temporary removed, the target left as it was
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            if isinstance(exc, WriteError):
                raise
            reason = getattr(exc, "strerror", None) or str(exc).strip().splitlines()[-1] or type(exc).__name__
            raise WriteError(f"{printable_path(path)}: cannot write: {reason}") from None
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise


@functools.lru_cache(maxsize=1)
def _new_file_mode():
    # mkstemp creates the file private (0600); the result gets the mode of any new file.
    # Read once: reading the umask means setting it, which other threads would see.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _fsync(name):
    fd = os.open(name, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_exr(path):
    """Read an RGB OpenEXR file.  Returns (image (H, W, 3) float32, header attributes dict)."""
    import OpenEXR
    path = str(path)
    if not os.path.exists(path):
        raise OSError(f"{path}: no such file")
    try:
        with OpenEXR.File(path) as f:
            header = dict(f.header())
            channels = f.channels()
            if "RGB" in channels:
                img = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            elif all(k in channels for k in "RGB"):
                img = np.stack([np.asarray(channels[k].pixels, dtype=np.float32) for k in "RGB"], axis=-1)
            elif "RGBA" in channels:
                img = np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
            else:
                raise OSError(f"{path}: no R, G, B channels (has {sorted(channels)})")
    except RuntimeError as exc:
        raise OSError(f"{path}: not a readable OpenEXR file ({exc})") from None
    extra = {k: v for k, v in header.items() if k not in _STANDARD_KEYS}
    return np.ascontiguousarray(img), extra


def linear_to_srgb(x):
    """The sRGB transfer function (IEC 61966-2-1) on linear values, clamped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def write_png(path, image, exposure=1.0):
    """Write an 8-bit sRGB PNG preview of a linear image (values clipped to [0, 1]).

    The name must end in ``.png``; written atomically like :func:`write_exr`."""
    from matplotlib.image import imsave
    path = Path(path)
    check_suffix(path, ".png")
    img = np.asarray(image, dtype=np.float64) * exposure
    rgb8 = np.round(linear_to_srgb(np.nan_to_num(img, nan=0.0)) * 255.0).astype(np.uint8)
    buf = io.BytesIO()
    imsave(buf, rgb8, format="png")
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(buf.getvalue())
    return path
