"""The built-in samplers, one module each (see ``docs/samplers-api.md``).

Nothing is imported here: :mod:`tracer.sampling.catalogue` reads each module's
``INFO`` entry from its source, and :mod:`tracer.sampling.registry` imports a
module when its sampler is first used.
"""
