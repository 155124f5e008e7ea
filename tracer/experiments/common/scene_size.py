"""The film size and thread count of an experiment's renders (studies, benchmarks, peers)."""
from __future__ import annotations

import dataclasses
import os


def small_scene(scene, width, height=None):
    """A copy of ``scene`` rendered at ``width`` x ``height`` pixels (same film rectangle)."""
    height = height or max(1, round(width * scene.camera.height / scene.camera.width))
    cam = dataclasses.replace(scene.camera, width=int(width), height=int(height))
    return dataclasses.replace(scene, camera=cam)


def _thread_count(threads):
    if threads:
        return int(threads)
    try:
        import numba
        return int(numba.get_num_threads())
    except Exception:  # pragma: no cover - numba always present with the tracer
        return os.cpu_count() or 1
