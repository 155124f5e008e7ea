"""Peer renderers: the same scene rendered by others, to compare with.

``cycles``         Blender Cycles in a bpy subprocess: study references, .blend export, a render server
``mitsuba_peer``   Mitsuba 3 as a render server (``python -m tracer bench time-to-error``)
``time_to_error``  time to a target error: this tracer against Cycles and Mitsuba

May import: ``experiments.common`` and the tracer below.  Not analysis, viewer or studies.
"""
