"""Runs ``tracer.render`` in a worker thread and exposes its progress to a poller.

bpy-free: the engine and the "Render with sampler" operator poll a
:class:`RenderJob` from Blender's thread; the tracer's kernels release the GIL
(``nogil=True``) so polling, Esc and the UI stay responsive.
"""
from __future__ import annotations

import threading
import time


def stats_line(done: int, total: int, sampler: str, randomize: str, samples_per_second: float,
               options=None) -> str:
    """The status text shared by the render window, the viewport and ``-b`` output
    (``options``: the render's ``sampler_options``, shown in the label as ``name{k=v}:randomize``)."""
    from ..tracer.base.labels import sampler_label
    rate = samples_per_second / 1e6
    return f"pass {done}/{total} · {sampler_label(sampler, randomize, options)} · {rate:.1f} M samples/s"


def done_line(result) -> str:
    """What a finished (or cancelled) render says: spp, seconds, ``sampler:randomize``, rate."""
    from ..tracer.base.labels import sampler_label
    label = result.params.get("sampler_label") or sampler_label(result.params["sampler"], result.params["randomize"])
    text = f"{result.spp} spp in {result.seconds:.2f} s · {label} · {result.samples_per_second / 1e6:.1f} M samples/s"
    return "cancelled: kept " + text if result.cancelled else text


def error_text(exc: BaseException) -> str:
    """One line for a failed render: the message of a setting error, else the exception's type too."""
    return str(exc) if isinstance(exc, (ValueError, RuntimeError)) else f"{type(exc).__name__}: {exc}"


class RenderJob:
    """One render of ``scene`` with ``kwargs`` (tracer.render keywords) on a thread."""

    def __init__(self, scene, kwargs: dict):
        self.scene = scene
        self.kwargs = dict(kwargs)
        self.cancel_event = threading.Event()
        self._lock = threading.Lock()
        self._progress = None           # (done, total, image, samples/s)
        self._version = 0
        self.result = None
        self.error = None
        self.started = None
        self.note = None                # e.g. "compiling sampler 'r2' (first use ...)", set by the worker
        self._thread = threading.Thread(target=self._run, name="sampling-lab-render", daemon=True)

    # -- worker side -------------------------------------------------------
    def _on_progress(self, p):
        with self._lock:
            self._progress = (int(p.done_spp), int(p.total_spp), p.image, float(p.samples_per_second))
            self._version += 1

    def _announce(self, message):
        print(f"Sampling Lab: {message}", flush=True)
        self.note = message

    def _run(self):
        try:
            from ..tracer.sampling import entries
            entries.announce = self._announce          # a plug-in sampler's first compile
            from ..tracer import render
            self.result = render(self.scene, progress=self._on_progress, cancel=self.cancel_event, **self.kwargs)
        except BaseException as exc:          # reported on the main thread
            self.error = exc

    # -- poller side -------------------------------------------------------
    def start(self) -> "RenderJob":
        self.started = time.perf_counter()
        self._thread.start()
        return self

    def cancel(self) -> None:
        self.cancel_event.set()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds; True when the render has ended."""
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def progress(self):
        """(version, done, total, image or None, samples/s); version grows with each pass."""
        with self._lock:
            if self._progress is None:
                return self._version, 0, int(self.kwargs.get("spp", 0)), None, 0.0
            done, total, image, sps = self._progress
            return self._version, done, total, image, sps

    def join(self) -> None:
        self._thread.join()

    def error_text(self) -> str:
        return error_text(self.error)
