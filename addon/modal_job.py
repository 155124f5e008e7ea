"""The shared life cycle of operators that run a worker-thread job: block in
scripted (``-b``) runs, otherwise poll it from a modal timer with a progress bar."""
from __future__ import annotations

import bpy


class WorkerJobOperator:
    """Mix-in for an Operator with ``_start(context) -> job or None`` and
    ``_finish(context, job) -> set``; its ``modal`` calls :meth:`_end_modal`
    once the job has stopped running."""

    def _launch(self, context, job, interval):
        """Block on ``job`` without a window, else start the modal timer."""
        if context.window is None or bpy.app.background:
            job.join()                      # scripted use (-b): block
            return self._finish(context, job)
        wm = context.window_manager
        self._job = job
        self._timer = wm.event_timer_add(interval, window=context.window)
        wm.progress_begin(0, 1)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end_modal(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)
        return self._finish(context, self._job)
