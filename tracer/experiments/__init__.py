"""Experiments: the speed-accuracy trade measured, and why it comes out as it does.

Folders, each importing only those before it (``tests/test_import_graph.py``):

``common``    sampler specs, point sources, storage, metrics, figure layout
``analysis``  spectra, error estimates, dimensions, pixel forensics
``peers``     other renderers: Cycles, Mitsuba, time to error (beside ``analysis``, neither imports the other)
``viewer``    projections, rasterised charts, matplotlib figures, the viewer
``studies``   the render study, ``integrate``, their Dask cluster

``bench``, ``analysis_bench`` (here) time them against targets: ``python -m tracer.experiments.bench``.
The command-line front ends are ``tracer.cli``'s.  May import: the tracer below
(base ... render, the ``tracer`` package's API); never ``tracer.cli``.  matplotlib is imported lazily.

See ``docs/experiments.md`` and ``docs/architecture.md``.
"""
