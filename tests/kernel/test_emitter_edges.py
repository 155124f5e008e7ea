"""The supersampled emission of emitter-outline pixels (tracer.kernel.emitter_edges).

Independent references: the exact coverage of a pixel by a straight emitter
edge (closed form), the scatter of independent renders (seeds) for the
variance, numpy ray casting against the emitter for the mask, and scipy's
periodic k-d tree for the lattice's minimum distance.
"""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

import tracer
from tracer.kernel.emitter_edges import lattice_generator, outline_edges
from tracer.scene.model import Camera, Component, Light, Material, Mesh, Scene
from tracer.kernel.scene_arrays import flatten_scene


def _quad_scene(corners, *, size=8, aperture=0.0, focus=1.0, radiance=4.0, film=0.5):
    """A pinhole (or thin-lens) camera at the origin looking along -z at an
    emissive quad (4 corners, world = camera space), nothing else."""
    cam = Camera(to_world=np.eye(4), width=size, height=size, film_rect=(-film, film, -film, film),
                 aperture_radius=aperture, focus_distance=focus)
    mats = [Material("lamp", components=[], emission=(radiance,) * 3)]
    mesh = Mesh("quad", vertices=np.asarray(corners, dtype=np.float64), triangles=np.array([[0, 1, 2], [0, 2, 3]]),
                material_ids=np.zeros(2, dtype=np.int64))
    return Scene(camera=cam, materials=mats, meshes=[mesh], background=(0.0, 0.0, 0.0))


def _half_plane_scene(x_edge, **kw):
    """An emitter on the plane z = -1 covering x < x_edge of the (film-sized) view."""
    return _quad_scene([(-3.0, -3.0, -1.0), (x_edge, -3.0, -1.0), (x_edge, 3.0, -1.0), (-3.0, 3.0, -1.0)], **kw)


# ---------------------------------------------------------------- the lattice of shifts

@pytest.mark.parametrize("m", [2, 3, 4, 5, 7, 8, 12, 13, 16, 21, 32, 34, 55, 64])
def test_lattice_generator_is_coprime_and_farthest_apart(m):
    g = lattice_generator(m)
    k = np.arange(m)
    assert math.gcd(g, m) == 1
    assert sorted(k * g % m) == list(k)             # both coordinates take all m values

    def min_distance(gen):
        pts = np.column_stack([k / m, (k * gen % m) / m])
        d, _ = cKDTree(pts, boxsize=1.0 + 1e-12).query(pts, k=2)
        return d[:, 1].min()
    best = max(min_distance(h) for h in range(1, m) if math.gcd(h, m) == 1)
    assert min_distance(g) == pytest.approx(best, rel=1e-12)


# ---------------------------------------------------------------- the mask

def _coverage(scene, n=24, lens=None):
    """Per pixel: which of n x n positions (and lens points) see the emitter,
    by numpy ray casting against its two triangles (Moller-Trumbore)."""
    c = scene.camera
    x0, x1, y0, y1 = c.film_rect
    v = scene.meshes[0].vertices
    tris = v[scene.meshes[0].triangles]
    u = (np.arange(n) + 0.5) / n
    px, py = np.meshgrid(np.arange(c.width), np.arange(c.height))
    fx = x0 + (px[..., None, None] + u[None, None, :, None]) / c.width * (x1 - x0)
    fy = y1 - (py[..., None, None] + u[None, None, None, :]) / c.height * (y1 - y0)
    fx, fy = np.broadcast_arrays(fx, fy)
    lens = [(0.0, 0.0)] if lens is None else lens
    hit_any = np.zeros((c.height, c.width), bool)
    miss_any = np.zeros((c.height, c.width), bool)
    for lx, ly in lens:
        f = c.focus_distance
        o = np.array([lx, ly, 0.0])
        d = np.stack([fx * f - lx, fy * f - ly, np.full(fx.shape, -f)], axis=-1)
        hit = np.zeros(fx.shape, bool)
        for a, b, cc in tris:
            e1, e2 = b - a, cc - a
            pv = np.cross(d, e2)
            det = pv @ e1
            tv = o - a
            qv = np.cross(tv, e1)
            uu = (pv @ tv) / det
            vv = (d @ qv) / det
            t = (e2 @ qv) / det
            hit |= (uu >= 0) & (vv >= 0) & (uu + vv <= 1) & (t > 0)
        hit_any |= hit.any(axis=(2, 3))
        miss_any |= (~hit).any(axis=(2, 3))
    return hit_any, miss_any


@pytest.mark.parametrize("aperture", [0.0, 0.05])
def test_mask_holds_every_pixel_the_outline_crosses(aperture):
    # A flat quad on an oblique plane: its outline crosses pixels at all angles.
    xy = [(-0.31, -0.17), (0.27, -0.29), (0.35, 0.21), (-0.22, 0.33)]
    scene = _quad_scene([(x, y, -1.2 + 0.5 * x + 0.3 * y) for x, y in xy], size=32, aperture=aperture, focus=1.0)
    mask = flatten_scene(scene).emitter_px.astype(bool)
    # The lens's centre and rim (where the circle of confusion is widest).
    lens = None if aperture == 0 else [(0.0, 0.0)] + [(aperture * math.cos(t), aperture * math.sin(t))
                                                      for t in np.arange(16) * math.pi / 8]
    hit, miss = _coverage(scene, lens=lens)
    edge = hit & miss                    # some positions see the emitter and some do not
    assert edge.sum() > 40
    assert np.all(mask[edge]), np.argwhere(edge & ~mask)
    # ... and little else: the pixels it marks are edge pixels or touch one.
    grown = edge.copy()
    grown[1:] |= edge[:-1]
    grown[:-1] |= edge[1:]
    grown[:, 1:] |= grown[:, :-1].copy()
    grown[:, :-1] |= grown[:, 1:].copy()
    assert np.all(grown[mask])


def test_mask_drops_the_shared_diagonal_of_a_flat_quad_and_keeps_a_silhouette():
    scene = _half_plane_scene(0.0)
    a = flatten_scene(scene)
    emissive = np.arange(len(a.tri_v))
    edges = outline_edges(a.tri_v, a.tri_ng, a.tri_i[:, 0], emissive)
    assert len(edges) == 4                          # the quad's four sides, not its diagonal
    # A folded pair (a roof along y): the ridge v1-v2 is no silhouette from above, one from the side.
    v = np.array([[-1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 1.0], [1.0, 0, 0]])
    tri_v = np.array([np.concatenate(v[[0, 1, 2]]), np.concatenate(v[[1, 3, 2]])])
    ng = np.array([[-1.0, 0, 1.0], [1.0, 0, 1.0]]) / math.sqrt(2.0)
    mat = np.zeros(2, dtype=np.int64)
    above = outline_edges(tri_v, ng, mat, [0, 1], eye=(0.0, 0.5, 5.0))
    side = outline_edges(tri_v, ng, mat, [0, 1], eye=(5.0, 0.5, 0.5))
    ridge = tuple(v[1]) + tuple(v[2])
    assert ridge not in {tuple(e) for e in above}
    assert ridge in {tuple(e) for e in side}


def test_mask_marks_every_pixel_when_an_outline_passes_through_the_lens():
    # A flat quad whose edge runs along the optical axis through the lens (radius 0.01): seen
    # from the lens points beside it, that edge crosses every part of the view.
    corners = [(0.002, 0.002, 0.5), (0.002, 0.002, -2.0), (0.5, 0.3, -2.0), (0.5, 0.3, 0.5)]
    assert flatten_scene(_quad_scene(corners, aperture=0.01)).emitter_px.all()
    # The same quad moved off the lens: only pixels near its outline.
    moved = [(x + 0.05, y, z) for x, y, z in corners]
    assert not flatten_scene(_quad_scene(moved, aperture=0.01)).emitter_px.all()


@pytest.mark.parametrize("far", [1e3, 1e12])
def test_mask_of_an_emitter_reaching_far_beyond_the_view_is_its_edge_column(far):
    # The half plane x < 0.0371 on z = -1, its other edges `far` away: only the column the
    # near edge crosses (column 4 of 8 on the film [-0.5, 0.5]) is an outline pixel.
    scene = _quad_scene([(-far, -far, -1.0), (0.0371, -far, -1.0), (0.0371, far, -1.0), (-far, far, -1.0)])
    mask = flatten_scene(scene).emitter_px
    expected = np.zeros_like(mask)
    expected[:, 4] = 1
    assert np.array_equal(mask, expected)


def _point_light_mask(position, radius, size=16, aperture=0.0):
    """The mask of a camera-visible point light with a radius (its disk faces the
    shaded point, so its bounding box is that of the sphere), pinhole (or a lens
    focused at 1) at the origin looking along -z, film [-0.5, 0.5]^2 on z = -1."""
    cam = Camera(to_world=np.eye(4), width=size, height=size, film_rect=(-0.5, 0.5, -0.5, 0.5),
                 aperture_radius=aperture, focus_distance=1.0)
    light = Light("point", position=tuple(position), intensity=(1.0, 1.0, 1.0), radius=radius, camera_visible=True)
    return flatten_scene(Scene(camera=cam, lights=[light])).emitter_px.astype(bool)


def _rays_meeting(size, centre, radius, n=16, lens=((0.0, 0.0),)):
    """Per pixel of the camera above: whether some of n x n ray positions (from
    each lens point, through the focus plane z = -1) meet the sphere, and
    whether some meet its bounding box (numpy ray casting, slab test)."""
    u = (np.arange(n) + 0.5) / n
    px, py = np.meshgrid(np.arange(size), np.arange(size))
    fx = -0.5 + (px[..., None, None] + u[None, None, :, None]) / size
    fy = 0.5 - (py[..., None, None] + u[None, None, None, :]) / size
    fx, fy = np.broadcast_arrays(fx, fy)
    sphere_any = np.zeros((size, size), bool)
    box_any = np.zeros((size, size), bool)
    for lx, ly in lens:
        d = np.stack([fx - lx, fy - ly, -np.ones_like(fx)], axis=-1)
        c = np.asarray(centre, dtype=np.float64) - (lx, ly, 0.0)          # relative to the ray origin
        # Sphere: |t d - c| <= r for some t > 0.
        b = d @ c
        dd = np.einsum("...i,...i", d, d)
        disc = b * b - dd * (c @ c - radius * radius)
        t_far = (b + np.sqrt(np.maximum(disc, 0.0))) / dd
        sphere = (disc >= 0.0) & (t_far > 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (c - radius) / d
            t1 = (c + radius) / d
        near = np.maximum(np.minimum(t0, t1).max(axis=-1), 0.0)
        far = np.maximum(t0, t1).min(axis=-1)
        sphere_any |= sphere.any(axis=(2, 3))
        box_any |= (near <= far).any(axis=(2, 3))
    return sphere_any, box_any


@pytest.mark.parametrize("position", [(0.0, 0.0, 2.0), (3.0, 0.0, 0.0), (-2.0, 1.0, 0.3)])
def test_a_light_behind_or_beside_the_camera_marks_nothing(position):
    # Boxes wholly behind the camera's plane, or across it out of the view, were once marked
    # as "reaching the camera plane": every pixel, eight camera rays each, for nothing.
    assert not _point_light_mask(position, 0.5).any()


def test_a_light_across_the_camera_plane_marks_its_visible_part():
    centre, radius = (0.45, 0.1, -0.35), 0.4         # depths -0.05 .. 0.75: across the camera's plane
    mask = _point_light_mask(centre, radius)
    sphere, box = _rays_meeting(16, centre, radius)
    assert sphere.sum() > 10
    assert np.all(mask[sphere])                      # every pixel that sees the light
    rows, cols = np.nonzero(box)                     # ... and nothing beyond the box's pixels' rectangle
    inside = np.zeros_like(mask)
    inside[max(rows.min() - 1, 0):rows.max() + 2, max(cols.min() - 1, 0):cols.max() + 2] = True
    assert np.all(inside[mask])
    assert not mask.all()


@pytest.mark.parametrize("travel", [(0.0, 0.0, -1.0), (0.0, 0.0, 1.0)])
def test_a_sun_disk_marks_the_pixels_that_see_it(travel):
    # The sun lies opposite to where its light travels: behind the camera for travel -z
    # (the bundled outdoor and extremes scenes: every pixel was marked), ahead for +z.
    angle, size = 0.2, 16
    cam = Camera(to_world=np.eye(4), width=size, height=size, film_rect=(-0.5, 0.5, -0.5, 0.5))
    sun = Light("directional", direction=travel, irradiance=(1.0, 1.0, 1.0), angle=angle, camera_visible=True)
    mask = flatten_scene(Scene(camera=cam, lights=[sun])).emitter_px.astype(bool)
    u = (np.arange(16) + 0.5) / 16
    fx = -0.5 + (np.arange(size)[:, None] + u[None, :]).ravel() / size
    fy = 0.5 - (np.arange(size)[:, None] + u[None, :]).ravel() / size
    gx, gy = np.meshgrid(fx, fy)
    # Rays within the disk's angular radius of the direction towards the sun.
    towards = -np.asarray(travel)
    cos = (gx * towards[0] + gy * towards[1] - towards[2]) / np.sqrt(gx * gx + gy * gy + 1.0)
    sees = (cos >= math.cos(angle / 2)).reshape(size, 16, size, 16).any(axis=(1, 3))
    if travel[2] < 0:
        assert not sees.any() and not mask.any()
        return
    assert sees.sum() >= 4 and np.all(mask[sees])
    grown = sees.copy()
    for _ in range(2):
        grown[1:] |= grown[:-1].copy()
        grown[:-1] |= grown[1:].copy()
        grown[:, 1:] |= grown[:, :-1].copy()
        grown[:, :-1] |= grown[:, 1:].copy()
    assert np.all(grown[mask])


@pytest.mark.parametrize("position", [(3.0, 0.0, 0.0), (0.0, -2.5, 0.2)])
def test_a_light_beside_a_lens_marks_nothing(position):
    # Across the lens plane, but beside the lens: no ray through the lens (radius 0.05) reaches
    # it.  Its corners near the lens plane once gave circles of confusion wider than the image.
    assert not _point_light_mask(position, 0.5, aperture=0.05).any()


def test_a_light_across_the_lens_plane_marks_its_visible_part():
    # Depths -0.05 .. 0.85, the box clear of the lens (radius 0.05) where it crosses the lens plane.
    centre, radius, aperture = (0.65, 0.1, -0.4), 0.45, 0.05
    mask = _point_light_mask(centre, radius, aperture=aperture)
    rim = [(aperture * math.cos(t), aperture * math.sin(t)) for t in np.arange(16) * math.pi / 8]
    sphere, box = _rays_meeting(16, centre, radius, lens=[(0.0, 0.0)] + rim)
    assert sphere.sum() > 10
    assert np.all(mask[sphere])
    rows, cols = np.nonzero(box)
    inside = np.zeros_like(mask)
    inside[max(rows.min() - 1, 0):rows.max() + 2, max(cols.min() - 1, 0):cols.max() + 2] = True
    assert np.all(inside[mask])
    assert not mask.all()


def test_a_light_around_the_eye_marks_every_pixel():
    assert _point_light_mask((0.1, 0.0, 0.0), 0.5).all()


def test_mask_is_empty_without_camera_visible_emitters():
    scene = _half_plane_scene(0.03)
    scene.materials[0].light_object = True
    scene.materials[0].camera_visible = False
    assert not flatten_scene(scene).emitter_px.any()


# ---------------------------------------------------------------- the renderer

def _edge_pixel_values(x_edge, n, seeds, spp=16):
    scene = _half_plane_scene(x_edge, size=8)
    return np.array([tracer.render(scene, spp=spp, seed=s, integrator="nee", outline_samples=n,
                                   threads=1).image[..., 0].astype(np.float64) for s in seeds])


def test_outline_pixels_are_unbiased_and_less_noisy():
    # The edge x = 0.0371 on the plane z = -1 crosses pixel column 4 of the 8-pixel film
    # [-0.5, 0.5]: that column's exact value is L times the covered fraction of the pixel.
    x_edge, radiance = 0.0371, 4.0
    col = 4
    frac = (x_edge - (-0.5 + col / 8)) / (1 / 8)
    seeds = range(24)
    plain = _edge_pixel_values(x_edge, 1, seeds)
    fine = _edge_pixel_values(x_edge, 8, seeds)
    for imgs in (plain, fine):
        # Pixels the edge misses are exact: all emitter or none.
        assert np.all(imgs[:, :, :col] == radiance) and np.all(imgs[:, :, col + 1:] == 0.0)
        edge = imgs[:, :, col].ravel()                # 24 seeds x 8 rows, independent scrambles
        sem = edge.std(ddof=1) / math.sqrt(edge.size)
        assert abs(edge.mean() - radiance * frac) <= 4.0 * sem + 1e-6
    rms_plain = np.sqrt(np.mean((plain[:, :, col] - radiance * frac) ** 2))
    rms_fine = np.sqrt(np.mean((fine[:, :, col] - radiance * frac) ** 2))
    # Theory: eight shifted copies of a stratified set, each stratum's point uniform in it,
    # meet the edge in eight independent strata: the variance falls about 8x (RMSE 2.8x).
    assert rms_fine < 0.55 * rms_plain, (rms_fine, rms_plain)


def test_outline_light_is_unbiased_across_a_lit_edge():
    # Left of x = x_edge on the plane z = -1 an emitter, right of it a white diffuse plane lit
    # by a point light: an outline pixel's value is the emitter's radiance times its covered
    # fraction plus the integral of (albedo / pi) I cos / r^2 over the rest, which a fine
    # midpoint rule gives; one bounce (NEE of the point light, no other light path).
    x_edge, radiance, albedo, power = 0.0371, 4.0, 0.8, 0.05
    light = np.array([0.06, 0.01, -0.7])
    scene = _half_plane_scene(x_edge, size=8, radiance=radiance)
    scene.materials.append(Material("white", components=[Component("diffuse", color=(albedo,) * 3)]))
    scene.meshes.append(Mesh("wall", vertices=np.array([(x_edge, -3.0, -1.0), (3.0, -3.0, -1.0), (3.0, 3.0, -1.0),
                                                         (x_edge, 3.0, -1.0)]),
                             triangles=np.array([[0, 1, 2], [0, 2, 3]]), material_ids=np.ones(2, dtype=np.int64)))
    scene.lights.append(Light("point", position=tuple(light), intensity=(power,) * 3))
    col = 4
    assert flatten_scene(scene).emitter_px[:, col].all()
    n = 2048
    u = (np.arange(n) + 0.5) / n
    expected = []
    for row in range(8):
        x = -0.5 + (col + u[:, None]) / 8
        y = 0.5 - (row + u[None, :]) / 8
        q = np.stack(np.broadcast_arrays(x, y, np.full((1, 1), -1.0)), axis=-1)
        to = light - q
        r2 = (to ** 2).sum(-1)
        lit = albedo / math.pi * power * to[..., 2] / np.sqrt(r2) / r2
        expected.append(np.where(x < x_edge, radiance, lit).mean())
    values = {m: np.array([tracer.render(scene, spp=16, seed=s, integrator="nee", max_depth=1, outline_samples=m,
                                         threads=1).image[:, col, 0] for s in range(24)]) for m in (1, 8)}
    for m, v in values.items():
        err = v - np.array(expected)[None, :]
        sem = v.std(axis=0, ddof=1).mean() / math.sqrt(v.size)
        assert abs(err.mean()) <= 4.0 * sem + 1e-6, (m, err.mean(), sem)
    assert np.sqrt(np.mean((values[8] - expected) ** 2)) < 0.55 * np.sqrt(np.mean((values[1] - expected) ** 2))


def test_pixels_off_the_outline_are_unchanged():
    scene = tracer.load_scene(tracer.__path__[0] + "/../sample_scenes/cornell.json")
    scene.camera.width = scene.camera.height = 48
    mask = flatten_scene(scene).emitter_px.astype(bool)
    assert 0 < mask.sum() < 0.1 * mask.size
    a, b = (tracer.render(scene, spp=4, integrator="nee", max_depth=4, outline_samples=n, threads=2)
            for n in (1, 8))
    assert np.array_equal(a.image[~mask], b.image[~mask])
    assert not np.array_equal(a.image[mask], b.image[mask])
    # Seven more camera rays per sample in an outline pixel, and a shadow ray for each that
    # finds a surface to light.
    assert 7 * 4 * mask.sum() <= b.rays - a.rays <= 14 * 4 * mask.sum()
    assert b.params["outline_samples"] == 8


@pytest.mark.parametrize("bad", [0, -1, 4097, 2.5, True, "8"])
def test_bad_outline_samples_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="outline_samples"):
        tracer.render(_half_plane_scene(0.0), spp=1, outline_samples=bad)
