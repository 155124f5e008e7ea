"""The worker behind "Compare samplers": runs the tracer's study in a thread.

Plain Python (no bpy): the operator exports the scene on the main thread,
hands the tracer Scene to :class:`CompareJob`, polls :meth:`CompareJob.progress`
from its timer, and builds images from :attr:`CompareJob.summary` on the main
thread when the thread has finished.
"""
from __future__ import annotations

import threading
import traceback


class CompareJob:
    """Run ``tracer.experiments.studies.study.run_study`` in a worker thread.

    Parameters
    ----------
    scene : tracer Scene
    specs, spps, seeds, outdir, reference_spp, render_opts :
        As for :func:`run_study` (``render_opts``: the render settings the user chose -- integrator,
        max_depth, rr_start_depth, rr_threshold, mapping, threads -- and outline_samples, same_pattern,
        scene_path).
    cluster : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``) or ``local:N``: the renders
        run there, the rows still land in ``outdir/results.csv`` (see docs/experiments.md).
    """

    def __init__(self, scene, specs, spps, seeds, outdir, *, reference_spp=None, render_opts=None, cluster=None):
        self.scene, self.specs, self.spps, self.seeds, self.outdir = scene, specs, spps, seeds, outdir
        self.reference_spp = reference_spp
        self.cluster = cluster or None
        self.render_opts = dict(render_opts or {})
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._progress = (0, 1, "starting")
        self.summary = None
        self.error = None
        self.traceback = None
        self._thread = None

    def _on_progress(self, done, total, text):
        with self._lock:
            self._progress = (done, total, text)

    def progress(self):
        """(done, total, text) of the running study."""
        with self._lock:
            return self._progress

    def _run(self):
        from ...tracer.experiments.studies.study import run_study
        try:
            self.summary = run_study(self.scene, self.specs, self.spps, self.seeds, self.outdir,
                                     reference="auto", reference_spp=self.reference_spp, plots=False,
                                     progress=self._on_progress, cancel=self._stop, cluster=self.cluster,
                                     **self.render_opts)
        except Exception as exc:  # reported by the operator on the main thread
            self.error = exc
            self.traceback = traceback.format_exc()

    def start(self):
        self._thread = threading.Thread(target=self._run, name="sampling-lab-compare", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        """Ask the study to stop after the current render (finished rows are kept)."""
        self._stop.set()

    @property
    def stopped(self):
        return self._stop.is_set()

    @property
    def running(self):
        return self._thread is not None and self._thread.is_alive()

    def join(self, timeout=None):
        if self._thread is not None:
            self._thread.join(timeout)
