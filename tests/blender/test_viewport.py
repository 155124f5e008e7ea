"""Rendered viewport through the engine's own view_update / view_draw.

Headless bpy has no 3D view and no GPU context, so a stand-in plays Blender's
side: a context whose region_data holds the view and projection matrices
Blender computes for looking through the scene camera
(``Object.calc_matrix_camera``, Blender's own projection), and a display that
records what view_draw would upload.  The viewport's camera is rebuilt from
those matrices, so its picture must equal the F12 export of the same camera.
"""
from __future__ import annotations

import time
from types import SimpleNamespace

import bpy
import numpy as np
import pytest
from mathutils import Matrix

import scene_builders as sb
from sampling_lab import tracer
from sampling_lab.addon import viewport
from sampling_lab.addon.export import export_depsgraph
from sampling_lab.addon.prepare import render_arguments

W, H = 40, 30


class _Display:
    """Records the frames view_draw hands to the GPU display."""

    def __init__(self):
        self.frames = []

    def draw(self, engine, scene, frame, version, width, height):
        if not self.frames or self.frames[-1][1] != version:
            self.frames.append((frame, version, (width, height)))


class _ViewEngine:
    """Stands in for Blender's side of a RenderEngine during Rendered viewport shading."""
    from sampling_lab.addon.engine import SamplingLabRenderEngine as _Engine
    view_update = _Engine.view_update
    view_draw = _Engine.view_draw

    def __init__(self):
        self.stats = []

    def update_stats(self, _a, text):
        self.stats.append(text)


def _scene(empty_scene, spp=8):
    sb.add_camera(location=(0.3, -5, 0.8), rotation=(np.radians(82), 0, np.radians(3)), lens=40.0)
    sb.set_resolution(W, H)
    sb.add_box("Floor", (-3, -3, -1.1), (3, 3, -1.0), sb.new_material("Grey", color=(0.5, 0.5, 0.5)))
    sb.add_box("Block", (-0.5, -0.5, -1.0), (0.5, 0.5, 0.0), sb.new_material("Red", color=(0.8, 0.1, 0.1)))
    sb.add_light("Key", "AREA", 100.0, (0, -1, 3), size=1.0)
    sb.set_world((0.2, 0.3, 0.4))
    s = empty_scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed, s.integrator = "halton", "owen", spp, 5, "nee"
    return empty_scene


def _context(scene, view_matrix=None, perspective="CAMERA"):
    dg = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera
    window = cam.calc_matrix_camera(dg, x=W, y=H, scale_x=1.0, scale_y=1.0)
    view = view_matrix if view_matrix is not None else cam.matrix_world.inverted()
    return SimpleNamespace(scene=scene, region=SimpleNamespace(width=W, height=H),
                           region_data=SimpleNamespace(view_matrix=view, window_matrix=window,
                                                       view_perspective=perspective))


def _drive(engine, context, display, timeout=120.0):
    """Draw like Blender does until the newest request has rendered all its samples."""
    session = viewport.session_of(engine)
    end = time.perf_counter() + timeout
    while True:
        engine.view_draw(context, bpy.context.evaluated_depsgraph_get())
        f = session.frame
        if session.error or (f is not None and f.generation == session.generation and f.done == f.total
                             and session.wait_idle(0.0)):
            break
        assert time.perf_counter() < end, "viewport did not finish"
        time.sleep(0.01)
    engine.view_draw(context, bpy.context.evaluated_depsgraph_get())
    return session


def _f12_image(scene, **overrides):
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene)
    return exported.scene, tracer.render(exported.scene, **dict(render_arguments(scene.sampling_lab), **overrides))


@pytest.fixture
def engine(empty_scene):
    e = _ViewEngine()
    yield e
    viewport.free(e)


def test_view_camera_equals_the_exported_camera(empty_scene):
    scene = _scene(empty_scene)
    ctx = _context(scene)
    cam = viewport.view_camera(ctx.region_data, W, H)
    ref = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene).scene.camera
    np.testing.assert_allclose(cam.film_rect, ref.film_rect, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(cam.to_world, ref.to_world, atol=1e-6)
    ortho = _context(scene).region_data
    scene.camera.data.type = "ORTHO"
    ortho.window_matrix = scene.camera.calc_matrix_camera(bpy.context.evaluated_depsgraph_get(), x=W, y=H)
    assert viewport.view_camera(ortho, W, H) is None


def test_progressive_passes_end_in_the_f12_image(engine, empty_scene):
    scene = _scene(empty_scene, spp=8)
    ctx = _context(scene)
    session = viewport.session_of(engine, create=True)
    published, publish = [], session._publish

    def record(gen, p, queued, **kw):             # every pass the worker hands to the view
        stop = publish(gen, p, queued, **kw)
        published.append(int(p.done_spp))
        return stop
    session._publish = record
    engine.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    display = _Display()
    session.display = display
    _drive(engine, ctx, display)
    assert published == [1, 2, 4, 8], published                          # refinement: 1, 2, 4, 8 spp
    done = [f.done for f, _, _ in display.frames]        # what the draws saw: a fast worker may skip some
    assert done == sorted(done) and done[-1] == 8, done
    assert all(size == (W, H) for _, _, size in display.frames)
    _, ref = _f12_image(scene)
    final = display.frames[-1][0].image
    assert final.shape == (H, W, 3)
    np.testing.assert_allclose(final, ref.image, rtol=1e-4, atol=1e-5)
    assert engine.stats[-1].startswith("pass 8/8 · halton:owen · ")        # the F12 stats line


def test_navigation_and_setting_changes_restart(engine, empty_scene):
    scene = _scene(empty_scene, spp=4)
    ctx = _context(scene)
    engine.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    display = _Display()
    session = viewport.session_of(engine)
    session.display = display
    _drive(engine, ctx, display)
    first_gen = session.generation
    # navigation: the view moves (no depsgraph update); view_draw notices and restarts
    moved = Matrix.Translation((0.4, 0.0, 0.0)) @ scene.camera.matrix_world
    ctx.region_data.view_matrix = moved.inverted()
    _drive(engine, ctx, display)
    assert session.generation == first_gen + 1
    scene.camera.matrix_world = moved
    bpy.context.view_layer.update()
    _, ref = _f12_image(scene)
    np.testing.assert_allclose(display.frames[-1][0].image, ref.image, rtol=1e-4, atol=1e-5)
    # a setting: another sampler -> view_update restarts with it
    scene.sampling_lab.sampler, scene.sampling_lab.randomize = "sobol", "owen"
    gen = session.generation
    engine.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    _drive(engine, ctx, display)
    assert session.generation > gen
    assert engine.stats[-1].startswith("pass 4/4 · sobol:owen · ")
    _, ref = _f12_image(scene)
    np.testing.assert_allclose(display.frames[-1][0].image, ref.image, rtol=1e-4, atol=1e-5)


def test_unchanged_updates_do_not_restart_and_free_stops_the_worker(empty_scene):
    scene = _scene(empty_scene, spp=1 << 16)           # would run for minutes
    ctx = _context(scene)
    e = _ViewEngine()
    e.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    session = viewport.session_of(e)
    session.display = _Display()
    e.view_draw(ctx, None)
    gen = session.generation
    e.view_update(ctx, bpy.context.evaluated_depsgraph_get())    # nothing changed
    e.view_draw(ctx, None)
    assert session.generation == gen
    deadline = time.perf_counter() + 120
    while session.frame is None and time.perf_counter() < deadline:
        time.sleep(0.01)
    assert session.frame is not None and session.frame.done < 1 << 16
    viewport.free(e)                                   # shading switched away: Blender frees the engine
    assert not session.alive


def test_depsgraph_update_filter():
    ob = bpy.data.objects.new("Empty", None)
    mat = bpy.data.materials.new("M")
    sel = SimpleNamespace(id=ob, is_updated_geometry=False, is_updated_transform=False, is_updated_shading=False)
    moved = SimpleNamespace(id=ob, is_updated_geometry=False, is_updated_transform=True, is_updated_shading=False)
    shading = SimpleNamespace(id=mat, is_updated_geometry=False, is_updated_transform=False,
                              is_updated_shading=False)
    assert not viewport.update_is_relevant(sel)       # selecting an object changes nothing
    assert viewport.update_is_relevant(moved)
    assert viewport.update_is_relevant(shading)


def test_orthographic_view_says_so(engine, empty_scene):
    scene = _scene(empty_scene)
    ctx = _context(scene)
    engine.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    viewport.session_of(engine).display = _Display()
    scene.camera.data.type = "ORTHO"
    ctx.region_data.window_matrix = scene.camera.calc_matrix_camera(bpy.context.evaluated_depsgraph_get(), x=W, y=H)
    ctx.region_data.view_perspective = "ORTHO"
    engine.view_draw(ctx, None)
    assert engine.stats[-1] == "Sampling Lab: orthographic views are not rendered (switch to a perspective view)"


def test_large_views_show_a_low_resolution_pass_first(engine, empty_scene, monkeypatch):
    monkeypatch.setattr(viewport, "PREVIEW_PIXELS", 300)            # 40x30 = 1200 pixels -> 1/2 resolution
    assert viewport.preview_factor(W, H) == 2 and viewport.preview_factor(20, 15) == 1
    published = []
    original = viewport.ViewportSession._publish

    def recording(self, *args, **kwargs):
        stop = original(self, *args, **kwargs)
        published.append(self.frame)
        return stop
    monkeypatch.setattr(viewport.ViewportSession, "_publish", recording)
    scene = _scene(empty_scene, spp=2)
    ctx = _context(scene)
    engine.view_update(ctx, bpy.context.evaluated_depsgraph_get())
    display = _Display()
    viewport.session_of(engine).display = display
    _drive(engine, ctx, display)
    assert [(f.preview, f.image.shape, f.done) for f in published] == \
        [(2, (15, 20, 3), 0), (1, (H, W, 3), 1), (1, (H, W, 3), 2)]
    _, ref = _f12_image(scene)
    np.testing.assert_allclose(published[-1].image, ref.image, rtol=1e-4, atol=1e-5)
