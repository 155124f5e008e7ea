"""The 4-wide BVH against brute force: every triangle tested for every ray.

Random triangle soups (overlapping, of very different sizes) and random rays from
inside and outside them: the closest hit through the tree is the closest of the
brute-force hits (the same triangle, the same t), an any-hit query finds a hit
exactly when brute force finds one before t_max, and a skipped triangle is never
returned.  Brute force uses the same triangle test (Woop et al. 2013), so the two
must agree exactly; the tree only decides which triangles are tested.
"""
import math

import numpy as np
import pytest

import tracer  # noqa: F401  (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.geometry.bvh import build_bvh, intersect_bvh
from tracer.geometry.triangle import intersect_triangle, prepare_ray


@njit(cache=True)
def _brute(tri_v, o, d, t_max, skip):
    kx, ky, kz, sx, sy, sz, ox, oy, oz = prepare_ray(o, d)
    best, bt = -1, t_max
    for i in range(tri_v.shape[0]):
        if i == skip:
            continue
        t, _b0, _b1, _b2 = intersect_triangle(tri_v, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, bt)
        if t > 0.0:
            best, bt = i, t
    return best, bt


@njit(cache=True)
def _compare(tri_v, nb, ni, stack, origins, dirs, t_max, skips, out):
    for r in range(origins.shape[0]):
        o = (origins[r, 0], origins[r, 1], origins[r, 2])
        d = (dirs[r, 0], dirs[r, 1], dirs[r, 2])
        bi, bt = _brute(tri_v, o, d, t_max[r], skips[r])
        ti, tt, _b0, _b1, _b2 = intersect_bvh(o, d, 0.0, t_max[r], skips[r], False, 0, tri_v, nb, ni, stack)
        ai, _at, _a0, _a1, _a2 = intersect_bvh(o, d, 0.0, t_max[r], skips[r], True, 0, tri_v, nb, ni, stack)
        out[r, 0], out[r, 1], out[r, 2], out[r, 3], out[r, 4] = bi, bt, ti, tt, ai


def _soup(rng, n):
    centres = rng.uniform(-5, 5, (n, 1, 3))
    sizes = np.exp(rng.uniform(np.log(0.05), np.log(4.0), (n, 1, 1)))
    return (centres + sizes * rng.normal(size=(n, 3, 3))).reshape(n, 9)


@pytest.mark.parametrize("n", [1, 3, 7, 40, 600])
def test_wide_bvh_finds_what_brute_force_finds(n):
    rng = np.random.default_rng(n)
    tri = _soup(rng, n)
    order, nb, ni, stack_size = build_bvh(tri)
    tv = np.ascontiguousarray(tri[order])
    m = 3000
    origins = rng.uniform(-7, 7, (m, 3))
    dirs = rng.normal(size=(m, 3))
    aimed = rng.random(m) < 0.5                    # half aimed at a point of a random triangle
    b = rng.dirichlet(np.ones(3), m)
    targets = np.einsum("mk,mkj->mj", b, tri[rng.integers(0, n, m)].reshape(m, 3, 3))
    dirs[aimed] = (targets - origins)[aimed]
    dirs[rng.random((m, 3)) < 0.1] = 0.0           # axis-parallel rays: zero components
    dirs[~dirs.any(axis=1), 2] = 1.0
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    t_max = np.where(rng.random(m) < 0.5, math.inf, rng.uniform(0.5, 10.0, m))
    skips = np.where(rng.random(m) < 0.3, rng.integers(0, n, m), -1)
    out = np.zeros((m, 5))
    _compare(tv, nb, ni, np.empty(stack_size, np.int64), origins, dirs, t_max, skips, out)
    brute_i, brute_t, tree_i, tree_t, any_i = out.T
    hit = brute_i >= 0
    assert hit.sum() > 0.1 * m                       # the rays do meet the soup
    np.testing.assert_array_equal(tree_i >= 0, hit)
    np.testing.assert_array_equal(tree_t[hit], brute_t[hit])
    # The same triangle, unless another one is hit at exactly the same t (a shared point).
    same = tree_i[hit] == brute_i[hit]
    assert same.mean() > 0.999
    np.testing.assert_array_equal(any_i >= 0, hit)
    assert not np.any((any_i == skips) & (skips >= 0)) and not np.any((tree_i == skips) & (skips >= 0))
    # An any-hit answer is a real hit before t_max: recheck it alone.
    for r in np.nonzero(any_i >= 0)[0][:200]:
        k = int(any_i[r])
        t, *_ = intersect_triangle(tv, k, *prepare_ray(tuple(origins[r]), tuple(dirs[r])), t_max[r])
        assert 0 < t < t_max[r] or t == t_max[r]


def test_wide_nodes_hold_every_triangle_once():
    rng = np.random.default_rng(3)
    tri = _soup(rng, 257)
    order, nb, ni, _stack = build_bvh(tri)
    assert sorted(order) == list(range(257))
    first, count = ni[:, :4], ni[:, 4:]
    covered = np.concatenate([np.arange(f, f + c) for f, c in zip(first[count > 0], count[count > 0])])
    assert sorted(covered) == list(range(257))
    # interior lanes name every node but the root exactly once
    assert sorted(first[count == 0]) == list(range(1, len(nb)))
