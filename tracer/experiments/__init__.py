"""Experiments: the speed-accuracy trade measured, and why it comes out as it does.

Modules (one concept each; matplotlib is imported lazily, never here):

``integrands``        test integrands with exact integrals and Hardy-Krause variations
``convergence``       error statistics over randomizations, log-log slope fits with CIs
``store``             atomic, resumable CSV/JSON files
``integrate``         the integrand test bed (``python -m tracer integrate``)
``study``             the render convergence study (``python -m tracer study``)
``metrics``           image error metrics (RMSE, relMSE, bias)
``projection``        projections, elementary-interval grids, pair discrepancies, rasterised views
``pair_discrepancy``  O(n log n) 2-D L2-star discrepancy for the pairs matrix
``raster``            numpy rasteriser and PNG I/O (no matplotlib; used inside Blender)
``charts``            rasterised log-log charts and crop montages (Blender)
``plots``, ``viewer_mpl``  matplotlib figures, the interactive viewer
``figure_layout``     the figures' shared layout: margins, legends, base-2 and log ticks, fitted ranges
``view``              the projection viewer (``python -m tracer view``)
``cycles``            Cycles reference / .blend export through a bpy subprocess
``cli``               registers ``study``, ``integrate``, ``view``
``bench``             ``python -m tracer.experiments.bench`` (timings vs targets)

See ``docs/experiments.md``.
"""
