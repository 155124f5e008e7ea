"""Texture lookups (tracer.kernel.textures) against independent sources: scipy's
spline interpolation (scipy.ndimage.map_coordinates: order 1 is bilinear, order 3
without prefiltering is the uniform cubic B-spline of Cycles' cubic interpolation;
its modes are the extensions), hand-computed values, and Cycles' checker formula
evaluated in float32 as Cycles does."""
import numpy as np
import pytest
from scipy import ndimage

from tracer.kernel.textures import (EXTENSIONS, INTERPOLATIONS, N_TEX_COLS, T_COLOR1, T_COLOR2, T_EXT, T_HEIGHT,
                                    T_INTERP, T_OFFSET, T_SCALE, T_TYPE, T_WIDTH, TEX_CHECKER, bspline_weights,
                                    texture_rgb)
from tracer.kernel.scene_arrays import texture_table
from tracer.scene.model import Texture

# scipy's boundary modes for Cycles' extensions (texel centres at integer coordinates).
SCIPY_MODE = {"repeat": "grid-wrap", "extend": "nearest", "clip": "grid-constant", "mirror": "reflect"}


def _table(texels, interpolation, extension):
    tex, flat = texture_table([Texture("image", texels=np.asarray(texels, np.float32),
                                       interpolation=interpolation, extension=extension)])
    return tex, flat


def _lookup(tex, flat, u, v, k=0):
    return np.array([texture_rgb(tex, flat, k, float(a), float(b)) for a, b in zip(u, v)])


def _scipy(texels, u, v, order, mode):
    h, w = texels.shape[:2]
    coords = np.array([np.asarray(v) * h - 0.5, np.asarray(u) * w - 0.5])
    return np.stack([ndimage.map_coordinates(texels[:, :, c].astype(np.float64), coords, order=order, mode=mode,
                                             prefilter=False, cval=0.0) for c in range(3)], axis=1)


@pytest.mark.parametrize("extension", ["repeat", "extend", "clip", "mirror"])
@pytest.mark.parametrize("interpolation,order", [("linear", 1), ("cubic", 3)])
def test_linear_and_cubic_match_scipy_splines(interpolation, order, extension):
    rng = np.random.default_rng(7)
    texels = rng.uniform(0.0, 1.0, (5, 7, 3)).astype(np.float32)
    tex, flat = _table(texels, interpolation, extension)
    # Inside, at the edges and (repeat, extend, clip, mirror) well outside [0, 1]^2.
    u = np.concatenate([rng.uniform(-1.3, 2.2, 400), [0.0, 1.0, 0.5 / 7, 1 - 0.5 / 7, 1e-9, 1 - 1e-9]])
    v = np.concatenate([rng.uniform(-1.3, 2.2, 400), [0.0, 1.0, 0.5 / 5, 1 - 0.5 / 5, 1e-9, 1 - 1e-9]])
    got = _lookup(tex, flat, u, v)
    want = _scipy(texels, u, v, order, SCIPY_MODE[extension])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_linear_hand_values():
    """Bilinear by hand: texel centres give the texels, the point midway between four
    centres their mean, a point a quarter of the way the weights 3/4, 1/4."""
    texels = np.array([[[0.0] * 3, [1.0] * 3], [[0.5] * 3, [0.25] * 3]], np.float32)   # row 0 = bottom
    tex, flat = _table(texels, "linear", "extend")
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.25, 0.25), (0.0,) * 3, atol=1e-15)
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.75, 0.25), (1.0,) * 3, atol=1e-15)
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.25, 0.75), (0.5,) * 3, atol=1e-15)
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.5, 0.5), ((0 + 1 + 0.5 + 0.25) / 4,) * 3, atol=1e-15)
    # u = 0.375: a quarter of the way from the centre of column 0 (0.25) to column 1 (0.75).
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.375, 0.25), (0.25,) * 3, atol=1e-15)
    # extend: beyond the left edge the edge texel.
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, -3.0, 0.25), (0.0,) * 3, atol=1e-15)


def test_cubic_hand_value_and_weights():
    """At a texel centre the cubic B-spline is (1/6, 4/6, 1/6) of the texel and its two
    neighbours in each direction; its weights are the B-spline basis, summing to 1."""
    for t in (0.0, 0.3, 0.99):
        w = bspline_weights(t)
        want = ((1 - t) ** 3 / 6, (3 * t ** 3 - 6 * t ** 2 + 4) / 6, (-3 * t ** 3 + 3 * t ** 2 + 3 * t + 1) / 6,
                t ** 3 / 6)
        np.testing.assert_allclose(w, want, atol=1e-15)
        assert abs(sum(w) - 1.0) < 1e-15
    texels = np.zeros((3, 3, 3), np.float32)
    texels[1, 1] = 1.0
    texels[1, 2] = 0.5
    tex, flat = _table(texels, "cubic", "clip")
    # Centre of texel (1, 1): (4/6)^2 * 1 + (4/6)(1/6) * 0.5 (its right neighbour).
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.5, 0.5), (16 / 36 + 4 / 36 * 0.5,) * 3, atol=1e-15)


@pytest.mark.parametrize("extension", ["repeat", "extend", "clip", "mirror"])
def test_closest_is_the_texel_under_the_point(extension):
    texels = np.arange(4 * 3 * 3, dtype=np.float32).reshape(4, 3, 3) / 36.0
    tex, flat = _table(texels, "closest", extension)
    rng = np.random.default_rng(3)
    u, v = rng.uniform(-2, 3, 300), rng.uniform(-2, 3, 300)
    for a, b in zip(u, v):
        i, j = int(np.floor(a * 3)), int(np.floor(b * 4))
        if extension == "repeat":
            i, j = i % 3, j % 4
        elif extension == "extend":
            i, j = min(max(i, 0), 2), min(max(j, 0), 3)
        elif extension == "mirror":
            i = i % 6 if i % 6 < 3 else 5 - i % 6
            j = j % 8 if j % 8 < 4 else 7 - j % 8
        want = texels[j, i] if 0 <= i < 3 and 0 <= j < 4 else np.zeros(3)
        np.testing.assert_array_equal(texture_rgb(tex, flat, 0, a, b), want)


def test_clip_is_black_outside_and_edges_are_wrapped():
    texels = np.ones((2, 2, 3), np.float32)
    texels[:, 0] = 0.2            # left column
    for interp in ("closest", "linear", "cubic"):
        tex, flat = _table(texels, interp, "clip")
        np.testing.assert_array_equal(texture_rgb(tex, flat, 0, 5.0, 0.5), (0.0,) * 3)
        np.testing.assert_array_equal(texture_rgb(tex, flat, 0, 0.5, -7.0), (0.0,) * 3)
    # Repeat: at u = 0 (the left edge) linear blends the left and the right column equally.
    tex, flat = _table(texels, "linear", "repeat")
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.0, 0.25), ((0.2 + 1.0) / 2,) * 3, atol=1e-7)
    tex, flat = _table(texels, "linear", "extend")
    np.testing.assert_allclose(texture_rgb(tex, flat, 0, 0.0, 0.25), (np.float32(0.2),) * 3, atol=1e-15)


def _cycles_checker(x, y, z):
    """svm_checker of Cycles' src/kernel/svm/checker.h, in float32 as there."""
    f = np.float32
    p = [(f(c) + f(0.000001)) * f(0.999999) for c in (x, y, z)]
    xi, yi, zi = (abs(int(np.floor(c))) for c in p)
    return 1.0 if ((xi % 2 == yi % 2) == bool(zi % 2)) else 0.0


def _checker_table(scale, c1=(0.9, 0.8, 0.7), c2=(0.1, 0.2, 0.3)):
    tex = np.zeros((1, N_TEX_COLS))
    tex[0, T_TYPE] = TEX_CHECKER
    tex[0, T_COLOR1:T_COLOR1 + 3] = c1
    tex[0, T_COLOR2:T_COLOR2 + 3] = c2
    tex[0, T_SCALE] = scale
    return tex, np.zeros((1, 3), np.float32)


def test_checker_matches_cycles_formula():
    c1, c2 = (0.9, 0.8, 0.7), (0.1, 0.2, 0.3)
    rng = np.random.default_rng(11)
    for scale in (1.0, 5.0, 3.7):
        tex, flat = _checker_table(scale, c1, c2)
        u, v = rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500)
        for a, b in zip(u, v):
            x, y = a * scale, b * scale
            if min(abs(x - round(x)), abs(y - round(y))) < 1e-4:
                continue              # float32 against float64 rounding at a cell edge
            want = c1 if _cycles_checker(x, y, 0.0) == 1.0 else c2
            assert texture_rgb(tex, flat, 0, a, b) == want
    # Exactly on a cell edge the offset puts the point in the cell below: (1, 0.5) is in cell
    # (0, 0) as (0.5, 0.5), whose parities agree, so color2; (0.5, 1) likewise.
    tex, flat = _checker_table(1.0, c1, c2)
    assert _cycles_checker(1.0, 0.5, 0.0) == 0.0 and texture_rgb(tex, flat, 0, 1.0, 0.5) == c2
    assert texture_rgb(tex, flat, 0, 0.5, 1.0) == c2
    assert texture_rgb(tex, flat, 0, 1.5, 0.5) == c1         # cells (1, 0): parities differ
    assert texture_rgb(tex, flat, 0, -0.5, 0.5) == c1        # |floor(-0.5)| = 1: odd


def test_texture_table_offsets_keep_images_apart():
    a = np.full((2, 3, 3), 0.25, np.float32)
    b = np.full((4, 1, 3), 0.75, np.float32)
    tex, flat = texture_table([Texture("image", texels=a, interpolation="closest"),
                               Texture("checker"), Texture("image", texels=b, interpolation="closest")])
    assert flat.shape == (2 * 3 + 4, 3)
    assert tex[2, T_OFFSET] == 6 and tex[2, T_WIDTH] == 1 and tex[2, T_HEIGHT] == 4
    assert tex[0, T_INTERP] == INTERPOLATIONS["closest"] and tex[0, T_EXT] == EXTENSIONS["repeat"]
    assert texture_rgb(tex, flat, 2, 0.5, 0.9) == (0.75, 0.75, 0.75)
    assert texture_rgb(tex, flat, 0, 0.9, 0.9) == (0.25, 0.25, 0.25)
