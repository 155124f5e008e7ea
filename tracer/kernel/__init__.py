"""The path-tracing kernel: Numba code that turns a scene and a sampler into radiance.

``integrator``     the render kernel (path tracing, next-event estimation, MIS)
``bsdf``           the material lobes: evaluation, sampling, pdfs
``lights``         light sampling for next-event estimation, and the pdfs MIS needs
``emitter_edges``  the outline lattice at emitter edges
``warps``, ``trig``, ``frame``  square-to-sphere maps, trigonometry, orthonormal frames
``layout``         which sample dimension each decision of a path takes
``scene_arrays``   the scene flattened into the kernel's arrays (BVH, lights, materials)
``enclosed_lights``  delta lights only caustic paths reach (wrapped in smooth glass or mirrors), for a warning
``kernel_args``, ``borrow``  the kernel's argument structs; array views without reference counting

May import: ``tracer.base``, ``tracer.geometry``, ``tracer.scene``, ``tracer.sampling``.
Not the render API (``tracer.render``), the experiments or the command line.
"""
