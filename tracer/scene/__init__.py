"""The scene: what is rendered, independent of how.

``model``            the dataclasses: ``Scene``, ``Camera``, ``Mesh``, ``Material``, ``Component``, ``Light``
``scene_io``         the scene file format (JSON + NPZ): ``load_scene``, ``save_scene``, ``SceneError``
``render_settings``  the render settings a scene file (or a flag) gives, resolved in one place
``scenes``           built-in scenes (the Cornell box)

May import: ``tracer.base``.  Not geometry, the sampler library or the kernel.
The dataclasses are re-exported here (``from tracer.scene import Scene``).
"""
from .model import Camera, Component, Light, Material, Mesh, Scene  # noqa: F401
