"""Geometry: rays against shapes, and the solid angle of shapes.

``triangle``             watertight ray-triangle intersection (Woop, Benthin and Wald)
``slab4``                the slab test of four boxes at once
``bvh``                  the bounding volume hierarchy: binned SAH build, 4-wide tree, traversal
``spherical``            spherical triangles: area and uniform solid-angle sampling
``spherical_rectangle``  spherical rectangles: solid-angle sampling of rectangle lights

May import: ``tracer.base``.  Not the scene, the sampler library or the kernel.
"""
