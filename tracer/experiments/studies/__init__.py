"""Studies: convergence measured over seeds, on renders and on integrands.

``study``          the render convergence study (``python -m tracer study``)
``integrate``      the integrand test bed (``python -m tracer integrate``)
``integrands``     test integrands with exact integrals and Hardy-Krause variations
``runner``, ``convergence``  per-curve statistics, log-log slope fits with CIs, stop checks
``cluster``        a study's tasks on a Dask cluster (client side)
``cluster_tasks``  the same tasks on a worker (imports ``study`` and ``integrate``)

May import: every other experiments folder (common, analysis, peers, viewer) and the tracer below.
"""
