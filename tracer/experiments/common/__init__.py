"""What every experiment shares: sampler specs, point sources, storage, metrics, figure layout.

``sampler_spec``, ``specs``, ``sources``  a sampler spec, the parsing of list arguments, point sources
``store``, ``provenance``  atomic, resumable CSV/JSON files; version, commit, machine and load of a run
``metrics``        image error metrics (RMSE, relMSE, bias)
``scene_size``     the film size and thread count of an experiment's renders
``figure_layout``  the figures' shared layout: margins, legends, base-2 and log ticks, fitted ranges

May import: the tracer below the experiments (base ... render, ``tracer``).  No other experiment folder.
"""
