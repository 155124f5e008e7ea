"""Sampling Lab's standalone path tracer and sampler library (no bpy).

Public API
----------
load_scene(path) -> Scene              read and validate a scene file
save_scene(scene, path)                write the JSON + NPZ pair
render(scene, *, sampler="sobol", randomize=None (sobol: "owen"), spp=16, seed=0,
       integrator="path", max_depth=None, threads=None, progress=None, sampler_options=None) -> RenderResult
points(sampler, n, dims, *, seed=0, randomize=None, start=0, **options) -> ndarray
    (``sampler`` may be a label ``name{key=value,...}:randomize``, e.g. "oa-bush{strength=3}:jitter")
samplers() -> list of sampler descriptions
discrepancy(points, method) -> float
    (methods: L2-star, CD, WD, MD, SD, L2-unanchored, L2-periodic, star; see tracer.base.discrepancies)
geometric_discrepancy(points, method="mindist"|"mst", metric="euclidean") -> float
update_discrepancy(x_new, points, initial_disc) -> float   (CD^2 after adding a point, as scipy)
t_value(sampler, m, dims=2, *, projections=None, **options) -> TValues
    (exact t of every 2-D projection, chosen higher ones and the whole set of a digital net's
    first b^m points: sobol, digital-net, faure-sequence, larcher-pillichshammer, hammersley)
p_alpha(sampler, n, dims, *, alpha=2, **options) -> float   (figure of merit of a rank-1 lattice)
"""
import sys as _sys

from .base.version import __version__

from .base import jit_cache as _jit_cache

if "bpy" not in _sys.modules:       # inside Blender the add-on chooses the cache folder
    _jit_cache.configure()
_jit_cache.file_kernels_by_package()      # a keyed folder serves these sources wherever they are

_LAZY = {
    "load_scene": ".scene.scene_io", "save_scene": ".scene.scene_io", "SceneError": ".scene.scene_io",
    "Scene": ".scene.model", "Camera": ".scene.model", "Material": ".scene.model", "Component": ".scene.model",
    "Mesh": ".scene.model", "Light": ".scene.model",
    "render": ".render", "RenderResult": ".render",
    "cornell_box": ".scene.scenes",
    "write_exr": ".base.imageio", "read_exr": ".base.imageio", "write_png": ".base.imageio",
    "points": ".sampling", "samplers": ".sampling", "register_sampler": ".sampling",
    "discrepancy": ".base.discrepancies", "geometric_discrepancy": ".base.discrepancies",
    "update_discrepancy": ".base.discrepancies",
    "t_value": ".sampling", "p_alpha": ".sampling",
    "predicted_variance": ".experiments.studies.variance_prediction",
    "variance_prediction": ".experiments.studies.variance_prediction",
}


def __getattr__(name):
    # Lazy so that importing the package (e.g. from Blender's register()) does no
    # work and does not import Numba before NUMBA_CACHE_DIR is set.
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'tracer' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(mod, __name__), name)
    globals()[name] = value
    return value


__all__ = sorted(_LAZY) + ["__version__"]


class _Package(_sys.modules[__name__].__class__):
    """The package whose ``render`` stays the function: importing the submodule
    ``tracer.render`` (``from tracer.render import x``) makes the import system set
    the package attribute ``render`` to that module, which would shadow the
    function of the same name; keep the function instead."""

    def __setattr__(self, name, value):
        if (name == "render" and getattr(value, "__name__", None) == f"{__name__}.render"
                and hasattr(value, "render")):
            value = value.render
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package

