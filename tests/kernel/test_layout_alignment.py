"""Every 2-D decision of a path starts at an even dimension (issue 26), so that a
pair-padded sampler gives it one of its 2-D sets (dimensions 2p, 2p + 1).

The check is on the values the renderer consumed (``record_pixel``): for every
2-D decision -- the pixel position, the lens position, and at every bounce the
light position (``nee``) and the BSDF direction -- the N = 64 = 2^m recorded
(u, v) pairs of one pixel must form the sampler's 2-D construction, counted
exactly in integers:

* a (0, m, 2)-net in base 2 -- every elementary interval
  [i / 2^a, (i + 1) / 2^a) x [j / 2^b, (j + 1) / 2^b) with a + b = m holds
  exactly one point -- for pmj02 (Christensen et al. 2018; a digit shift or
  Owen scrambling keeps nets), the padded Owen-scrambled Sobol' pairs (Burley
  2020), padded pmj02, ZSobol and the two blue-noise samplers;
* one point in each cell of the jittered 8 x 8 grid for ``stratified``;
* that grid and 64 strata along each axis for ``cmj`` (Kensler 2013).

Under the old layout (one span after the other without alignment, commit
986e4b0) 966 of the 1159 tests of this file failed; of its 2-D decisions at odd dimensions, the values failed
these counts for every sampler but the unrandomized ``stratified`` and ``cmj``,
whose 2-D sets are all the same set (so that the v of one and the u of the next
make a transposed copy of it).

The scenes are a closed box whose walls reflect with albedo 1 (one wall emits),
seen from inside: every path stays alive (throughput 1, so Russian roulette at
the default threshold 0.5 always continues) and reaches every bounce up to
``max_depth``; each configuration below changes which decisions exist (nee or
path, one light or two, lens, shutter, a material mixing two lobes, roulette
from bounce 1, from bounce 2 or off).
"""
import itertools

import numpy as np
import pytest

import tracer
from tracer.scene.model import Camera, Component, Light, Material, Scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import cube_quads

SPP = 64                 # N = 2^M samples of one pixel
M = 6
DEPTH = 4                # bounces every path takes
PIXEL = (1, 0)
# Pair-padded samplers and the 2-D construction each gives its sets (dimensions 2p, 2p + 1).
NETS = [("pmj02", "none"), ("pmj02", "digit-shift"), ("pmj02", "owen"), ("padded", "owen"),
        ("padded", "owen-exact"), ("padded", "digit-shift"), ("padded-pmj02", "owen"),
        ("padded-pmj02", "digit-shift"), ("zsobol", "owen"), ("zsobol", "none"), ("sobol-bluenoise", "owen"),
        ("pmj02-bluenoise", "owen")]
GRIDS = [("stratified", "jitter"), ("stratified", "none")]       # a jittered 8 x 8 grid
MULTI_JITTERED = [("cmj", "jitter"), ("cmj", "none")]            # 8 x 8 grid and 64 strata on each axis


def box_scene(*, lights, lens, shutter, mixed):
    """The camera at the centre of a closed cube of albedo-1 walls, one of them an
    emitting rectangle (``lights`` = 2 adds a point light inside)."""
    if mixed:
        lobes = [Component("diffuse", (1, 1, 1), weight=0.5),
                 Component("conductor", (1, 1, 1), roughness=0.0, weight=0.5)]
    else:
        lobes = [Component("diffuse", (1, 1, 1))]
    quads = cube_quads(1.0)
    meshes = [quads_to_mesh("walls", quads[1:], 0), quads_to_mesh("lamp", quads[:1], 1)]
    mats = [Material("wall", lobes), Material("lamp", lobes, emission=(1, 1, 1))]
    t = 0.5
    cam = Camera(to_world=look_at([0, 0, 0], [0.3, 0.2, 1.0], [0, 1, 0]), width=2, height=2,
                 film_rect=(-t, t, -t, t))
    if lens:
        cam.aperture_radius, cam.focus_distance = 0.05, 0.8
    if shutter:
        cam.shutter = (0.0, 0.5)
    extra = [Light("point", position=(0.2, -0.3, 0.1), intensity=(1, 1, 1))] if lights == 2 else []
    return Scene(camera=cam, materials=mats, meshes=meshes, lights=extra, source="<albedo-1 box>")


def is_02_net(points, m):
    """Whether the 2^m points form a (0, m, 2)-net in base 2 (exact counts)."""
    if np.any(points < 0) or np.any(points >= 1):
        return False
    for a in range(m + 1):
        b = m - a
        i = np.floor(points[:, 0] * 2.0 ** a).astype(np.int64)      # exact: scaling by a power of 2
        j = np.floor(points[:, 1] * 2.0 ** b).astype(np.int64)
        if not np.all(np.bincount(i * 2 ** b + j, minlength=2 ** m) == 1):
            return False
    return True


def is_grid(points, k):
    """Whether each cell of the k x k grid holds exactly one point."""
    i = np.floor(points[:, 0] * k).astype(np.int64)
    j = np.floor(points[:, 1] * k).astype(np.int64)
    return bool(np.all(np.bincount(i * k + j, minlength=k * k) == 1))


def is_multi_jittered(points, k):
    """A k x k grid whose two 1-D projections are stratified in k^2 intervals (Kensler 2013)."""
    return is_grid(points, k) and all(
        np.all(np.bincount(np.floor(points[:, c] * k * k).astype(np.int64), minlength=k * k) == 1) for c in (0, 1))


CONSTRUCTION = {**{s: ("(0, 6, 2)-net", lambda p: is_02_net(p, M)) for s in NETS},
                **{s: ("8 x 8 jittered grid", lambda p: is_grid(p, 8)) for s in GRIDS},
                **{s: ("8 x 8 multi-jittered set", lambda p: is_multi_jittered(p, 8)) for s in MULTI_JITTERED}}


def expected_pairs(integrator, lens):
    """The 2-D decisions of a path of DEPTH bounces (from the configuration, not the layout)."""
    pairs = {"pixel": ("pixel.x", "pixel.y")}
    if lens:
        pairs["lens"] = ("lens.u", "lens.v")
    for k in range(1, DEPTH + 1):
        if integrator == "nee":
            pairs[f"bounce{k}.light"] = (f"bounce{k}.light.u", f"bounce{k}.light.v")
        pairs[f"bounce{k}.bsdf"] = (f"bounce{k}.bsdf.u", f"bounce{k}.bsdf.v")
    return pairs


def expected_choices(integrator, lights, shutter, mixed, rr_start):
    """The 1-D decisions of a path of DEPTH bounces."""
    out = {"time"} if shutter else set()
    for k in range(1, DEPTH + 1):
        if integrator == "nee" and lights == 2:
            out.add(f"bounce{k}.light.choice")
        if mixed:
            out.add(f"bounce{k}.component")
        if rr_start and k >= rr_start:
            out.add(f"bounce{k}.rr")
    return out


# nee and path; one light and two; pinhole, lens, shutter, both; one lobe or two; rr from 1, from 2, off.
CONFIGS = [c for c in itertools.product(("nee", "path"), (1, 2), (False, True), (False, True), (False, True),
                                        (1, 2, 0))
           if c[0] == "nee" or c[1] == 1]          # the path integrator samples no light


def _id(c):
    integrator, lights, lens, shutter, mixed, rr = c
    return "-".join([integrator, f"{lights}light", "lens" if lens else "pinhole"] + (["shutter"] if shutter else [])
                    + (["mixed"] if mixed else []) + [f"rr{rr}" if rr else "norr"])


def _render(sampler, randomize, config, seed=3):
    integrator, lights, lens, shutter, mixed, rr = config
    scene = box_scene(lights=lights, lens=lens, shutter=shutter, mixed=mixed)
    return tracer.render(scene, sampler=sampler, randomize=randomize, spp=SPP, seed=seed, integrator=integrator,
                         max_depth=DEPTH, rr_start_depth=rr, record_pixel=PIXEL, threads=1)


def _check_decisions(res, config, construction):
    integrator, lights, lens, shutter, mixed, rr = config
    names = list(res.dimension_names)
    rec = np.asarray(res.recorded, np.float64)
    # The configuration has the decisions it should, whatever their order.
    assert set(names) >= expected_choices(integrator, lights, shutter, mixed, rr)
    assert not set(names) & ({"time"} - expected_choices(integrator, lights, shutter, mixed, rr))
    pairs = expected_pairs(integrator, lens)
    found = {n[:-2] for n in names if n.endswith((".u", ".v", ".x", ".y"))}
    assert found == set(pairs)
    for group, (first, second) in pairs.items():
        d = names.index(first)
        assert d % 2 == 0, f"{group} starts at the odd dimension {d}: {names}"
        assert names[d + 1] == second
        pts = rec[:, [d, d + 1]]
        assert np.all(np.isfinite(pts)), f"some path did not reach {group}"
        label, holds = construction
        assert holds(pts), f"{group} (dimensions {d}, {d + 1}) is not a {label}"


@pytest.mark.parametrize("sampler,randomize", list(CONSTRUCTION), ids=[f"{a}:{b}" for a, b in CONSTRUCTION])
@pytest.mark.parametrize("config", CONFIGS, ids=[_id(c) for c in CONFIGS])
def test_every_2d_decision_gets_one_2d_set_of_the_sampler(sampler, randomize, config):
    _check_decisions(_render(sampler, randomize, config), config, CONSTRUCTION[sampler, randomize])


def test_a_pair_astride_two_sets_is_no_net():
    # The check can fail: pmj02's dimensions 1 and 2 (pixel.y and the first value of
    # the next 2-D set) are not a net, in the renderer's values as in the sampler's points.
    res = _render("pmj02", "none", ("nee", 1, False, False, False, 1))
    rec = np.asarray(res.recorded, np.float64)
    assert is_02_net(rec[:, [0, 1]], M)
    assert not is_02_net(rec[:, [1, 2]], M)


def test_pads_are_neither_consumed_nor_counted():
    # Lens, shutter and the Cornell box's bounce (light u, v, BSDF u, v, rr) are odd spans:
    # the pads after them are in the names but never recorded, and a path of one camera ray
    # counts only the camera's five decisions.
    config = ("nee", 1, True, True, False, 1)
    res = _render("pmj02", "none", config)
    names = list(res.dimension_names)
    rec = np.asarray(res.recorded, np.float64)
    pads = [d for d, n in enumerate(names) if n.endswith(".pad")]
    assert [names[d] for d in pads] == ["camera.pad"] + [f"bounce{k}.pad" for k in range(1, DEPTH)]
    assert np.all(np.isnan(rec[:, pads]))
    used = [d for d in range(len(names)) if d not in pads]
    assert np.all(np.isfinite(rec[:, used]))
    assert names[-1] == f"bounce{DEPTH}.rr"      # the last bounce's own pad is not counted
    scene = box_scene(lights=1, lens=True, shutter=True, mixed=False)
    r0 = tracer.render(scene, sampler="pmj02", randomize="none", spp=4, integrator="nee", max_depth=0,
                       record_pixel=PIXEL, threads=1)
    assert r0.dims_used == 5 and r0.dimension_names == ["pixel.x", "pixel.y", "lens.u", "lens.v", "time"]


@pytest.mark.parametrize("rr_start", [0, 1, 2, 3, 5])
def test_every_layout_starts_its_pairs_and_bounces_at_even_dimensions(rr_start):
    # All combinations of the optional decisions, 12 bounces: the rule of tracer.kernel.layout,
    # and the kernel's bounce starts (integrator._bounce_base, from the LY_* slots) at
    # the first dimension of each bounce's names.
    from tracer.kernel.integrator import _bounce_base
    from tracer.kernel.layout import DimensionLayout
    for flags in itertools.product((False, True), repeat=5):
        layout = DimensionLayout(*flags, rr_start=rr_start)
        names = layout.names(12)
        slots = layout.as_array()
        for d, n in enumerate(names):
            if n.endswith((".u", ".x")):
                assert d % 2 == 0 and names[d + 1] == n[:-1] + ("v" if n.endswith(".u") else "y"), (flags, n)
        for k in range(1, 13):
            first = next(d for d, n in enumerate(names) if n.startswith(f"bounce{k}."))
            assert layout.bounce_base(k) == _bounce_base(slots, k) == first
        assert len(names) % 2 == 0
