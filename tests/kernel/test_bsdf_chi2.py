"""Chi-square goodness-of-fit of every sampling routine against its density
(the design of Mitsuba 3's ``chi2.py`` and pbrt-v4's bsdfs_test; numerics-pitfalls
P37 / test 39): sample directions, histogram them on a spherical grid, compare
with the expected counts N * (integral of the pdf over each cell) and require a
p-value above 0.01 with Sidak's correction over all the cases of this file.  A
sample in a cell of zero density fails outright.

The densities are written here from their definitions, independently of the
tracer: Lambert cos / pi; GGX visible-normal sampling G1(wo) D(h) / (4 cos_o)
(Heitz, JCGT 7(4), 2018, eq. 17 with the reflection Jacobian 1 / (4 wo.h));
a material's lobe mixture sum_c (w_c / W) pdf_c plus the atoms of its delta
lobes; a triangle sampled by area d^2 / (A cos_l) or by solid angle 1 / Omega
(Omega by Girard's theorem, the spherical excess); a disk facing the point
D^2 / (pi r^2 cos^3) (closed-form cell integrals); a sun cone 1 / (2 pi (1 - cos h)).
The pdfs the tracer returns with its samples (used by MIS) are compared with the
same definitions point by point.

Cells: v = 1 - cos(theta) about an axis (cell solid angle dv dphi), v edges
2 (k / n)^3 (fine near the axis, where peaked lobes put their mass) and uniform
phi; cell integrals by adaptive Gauss-Legendre cubature (or in closed form).
"""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

import tracer  # noqa: F401  (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.kernel.bsdf import (C_ALPHA, C_IOR, C_RB, C_RR, C_SCHLICK, C_TYPE, C_WEIGHT, DIELECTRIC, DIFFUSE, GGX,
                                MIRROR, N_COMP_COLS, eval_lobe, sample_material)
from tracer.kernel.lights import (L_PMF, L_SA_MIN, L_SOLID_ANGLE, SOLID_ANGLE_MAX, SOLID_ANGLE_MIN, choose_light,
                                  hittable_light_emission, sample_light, area_light_pdf)
from tracer.scene.model import Camera, Light, Material, Mesh, Scene
from tracer.kernel.scene_arrays import flatten_scene
from tracer.scene.scene_io import validate_scene

from test_tracer_light_sampling import girard

N_V, N_PHI = 20, 40              # light cones
N_THETA_BSDF, N_PHI_BSDF = 40, 80  # BSDFs: the upper hemisphere in 2.25-degree cells (pbrt: 80 x 160 sphere)
N_SAMPLES = 200_000
ALPHA = 0.01
N_CASES = 31                      # chi-square tests in this file (Sidak correction over all of them)
SIDAK = 1.0 - (1.0 - ALPHA) ** (1.0 / N_CASES)


# ---------------------------------------------------------------- independent closed forms (GGX)

def ggx_lambda(z, alpha):
    """Smith's Lambda for GGX at cos(theta) = z > 0 (Heitz 2014, eq. 72)."""
    z = np.asarray(z, dtype=float)
    tan2 = np.maximum(0.0, 1.0 - z * z) / np.maximum(z * z, 1e-300)
    return 0.5 * (np.sqrt(1.0 + alpha * alpha * tan2) - 1.0)


def ggx_d(hz, alpha):
    """Trowbridge-Reitz normal distribution at cos(theta_h) = hz > 0."""
    a2 = alpha * alpha
    return a2 / (np.pi * ((a2 - 1.0) * hz * hz + 1.0) ** 2)


def _half(wo, wi):
    h = wo + wi
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def ggx_vndf_pdf(wo, wi, alpha):
    """Density of wi = reflect(wo, m), m ~ D_wo (visible normals); wi in the upper hemisphere."""
    wi = np.atleast_2d(wi)
    h = _half(wo, wi)
    cos_h = h @ wo
    ok = (wi[:, 2] > 0) & (cos_h > 0) & (h[:, 2] > 0)
    g1 = 1.0 / (1.0 + ggx_lambda(wo[2], alpha))
    return np.where(ok, g1 * ggx_d(np.abs(h[:, 2]), alpha) / (4.0 * wo[2]), 0.0)


def ggx_f_cos(wo, wi, alpha, f0=1.0, schlick=False):
    """f(wo, wi) cos(theta_i) of the GGX microfacet BRDF with height-correlated Smith
    masking-shadowing G2 = 1 / (1 + Lambda_o + Lambda_i) (Heitz 2014, eq. 99)."""
    wi = np.atleast_2d(wi)
    h = _half(wo, wi)
    cos_h = h @ wo
    g2 = 1.0 / (1.0 + ggx_lambda(wo[2], alpha) + ggx_lambda(np.maximum(wi[:, 2], 1e-300), alpha))
    fr = f0 + (1.0 - f0) * (1.0 - np.clip(cos_h, 0, 1)) ** 5 if schlick else f0
    ok = (wi[:, 2] > 0) & (cos_h > 0)
    return np.where(ok, fr * ggx_d(np.abs(h[:, 2]), alpha) * g2 / (4.0 * wo[2]), 0.0)


def ggx_albedo(cos_o, alpha, f0=1.0, schlick=False):
    """Directional albedo int f cos dw_i of the GGX BRDF, by quadrature in the half vector:
    dw_i = 4 (wo.h) dw_h, and tan^2(theta_h) = alpha^2 u / (1 - u) turns D cos dw_h into
    du dphi / (2 pi), so rho = int_0^1 du int_0^2pi dphi / (2 pi) f cos 4 (wo.h) / (D cos_h).
    Adaptive in u (scipy.integrate.quad), 4096-point midpoint rule in phi."""
    from scipy import integrate
    wo = np.array([math.sqrt(max(0.0, 1 - cos_o * cos_o)), 0.0, cos_o])
    phi = (np.arange(4096) + 0.5) / 4096 * 2 * np.pi

    def inner(u):
        t2 = alpha * alpha * u / (1 - u)
        hz = 1 / math.sqrt(1 + t2)
        hs = math.sqrt(max(0.0, 1 - hz * hz))
        h = np.stack([hs * np.cos(phi), hs * np.sin(phi), np.full_like(phi, hz)], axis=1)
        cos_h = h @ wo
        wi = 2 * cos_h[:, None] * h - wo
        fc = ggx_f_cos(wo, wi, alpha, f0, schlick)
        return float(np.mean(fc * 4 * np.maximum(cos_h, 0) / (ggx_d(hz, alpha) * hz)))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)     # roundoff near 1e-9
        value, _err = integrate.quad(inner, 0.0, 1.0, limit=200, epsabs=1e-9, epsrel=1e-8)
    return value


def fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance (Born & Wolf), eta = n_t / n_i; 1 beyond the critical angle."""
    sin2_t = (1 - cos_i ** 2) / eta ** 2
    if sin2_t >= 1:
        return 1.0
    cos_t = math.sqrt(1 - sin2_t)
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp)


# ---------------------------------------------------------------- grid, cubature, chi-square

def v_edges(v_max=2.0):
    """Cone grids: v edges v_max (k / n)^3, fine near the axis."""
    return v_max * (np.arange(N_V + 1) / N_V) ** 3


PHI_EDGES = np.linspace(0.0, 2 * np.pi, N_PHI + 1)
# BSDF grid about the normal: theta uniform on [0, pi/2], so that the horizon (where a
# reflection lobe's density jumps to 0) is a cell edge; valid samples below it fail the test.
BSDF_V_EDGES = 1.0 - np.cos(np.linspace(0.0, np.pi / 2, N_THETA_BSDF + 1))
BSDF_V_EDGES[-1] = 1.0
BSDF_PHI_EDGES = np.linspace(0.0, 2 * np.pi, N_PHI_BSDF + 1)


def frame(axis):
    """Some right-handed orthonormal frame (s, t, axis) (the grid's; any frame will do)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    helper = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    s = np.cross(helper, a)
    s /= np.linalg.norm(s)
    return s, np.cross(a, s), a


def directions(v, phi, fr):
    """Unit directions at v = 1 - cos(theta), phi in the frame fr."""
    s, t, a = fr
    sin_t = np.sqrt(np.maximum(0.0, v * (2.0 - v)))
    return (np.multiply.outer(sin_t * np.cos(phi), s) + np.multiply.outer(sin_t * np.sin(phi), t)
            + np.multiply.outer(1.0 - v, a))


def to_grid(w, fr):
    """(v, phi) of unit directions w (N, 3); v from the chord, exact for narrow cones."""
    s, t, a = fr
    v = 0.5 * np.sum((w - a) ** 2, axis=1)
    phi = np.mod(np.arctan2(w @ t, w @ s), 2 * np.pi)
    return v, phi


def histogram(w, fr, ve, pe=PHI_EDGES):
    """Counts of directions w per (v, phi) cell; and how many fall beyond the last v edge."""
    v, phi = to_grid(w, fr)
    iv = np.searchsorted(ve, v, side="right") - 1
    ip = np.minimum(np.searchsorted(pe, phi, side="right") - 1, len(pe) - 2)
    outside = int(np.sum(iv >= len(ve) - 1))
    iv = np.minimum(iv, len(ve) - 2)
    h = np.zeros((len(ve) - 1, len(pe) - 1))
    np.add.at(h, (iv, ip), 1.0)
    return h, outside


_GX, _GW = np.polynomial.legendre.leggauss(5)


def _cubature(pdf, v0, v1, p0, p1):
    """5 x 5 Gauss-Legendre rule on rectangles (arrays) in (v, phi); dw = dv dphi."""
    vm, vh = 0.5 * (v0 + v1), 0.5 * (v1 - v0)
    pm, ph = 0.5 * (p0 + p1), 0.5 * (p1 - p0)
    vv = vm[:, None, None] + vh[:, None, None] * _GX[None, :, None]
    pp = pm[:, None, None] + ph[:, None, None] * _GX[None, None, :]
    vv, pp = np.broadcast_arrays(vv, pp)
    f = pdf(vv.ravel(), pp.ravel()).reshape(vv.shape)
    return np.einsum("kij,i,j->k", f, _GW, _GW) * vh * ph


def cell_integrals(pdf, ve, pe, atol, max_level=8):
    """Integral of a smooth pdf(v, phi) over every cell, refining a rectangle into four
    until the four children agree with it to ``atol`` (adaptive cubature)."""
    nv, nphi = len(ve) - 1, len(pe) - 1
    iv, ip = np.meshgrid(np.arange(nv), np.arange(nphi), indexing="ij")
    owner = (iv * nphi + ip).ravel()
    v0, v1 = ve[iv].ravel(), ve[iv + 1].ravel()
    p0, p1 = pe[ip].ravel(), pe[ip + 1].ravel()
    out = np.zeros(nv * nphi)
    coarse = _cubature(pdf, v0, v1, p0, p1)
    for level in range(max_level + 1):
        vm, pm = 0.5 * (v0 + v1), 0.5 * (p0 + p1)
        cv0 = np.concatenate([v0, vm, v0, vm])
        cv1 = np.concatenate([vm, v1, vm, v1])
        cp0 = np.concatenate([p0, p0, pm, pm])
        cp1 = np.concatenate([pm, pm, p1, p1])
        fine_parts = _cubature(pdf, cv0, cv1, cp0, cp1)
        fine = fine_parts.reshape(4, -1).sum(axis=0)
        done = np.abs(fine - coarse) <= atol * 4.0 ** -level
        if level == max_level:
            done[:] = True
        np.add.at(out, owner[done], fine[done])
        keep = np.tile(~done, 4)
        if not keep.any():
            break
        owner = np.tile(owner, 4)[keep]
        v0, v1, p0, p1, coarse = cv0[keep], cv1[keep], cp0[keep], cp1[keep], fine_parts[keep]
    return out.reshape(nv, nphi)


def chi2_pvalue(observed, expected):
    """Pearson's chi-square p-value after pooling the cells with expected count < 5 into one
    (merged with the smallest remaining cell if the pool itself stays below 5).  Fails the
    test for samples in a cell whose expected count is 0."""
    o = np.asarray(observed, dtype=float).ravel()
    e = np.asarray(expected, dtype=float).ravel()
    zero = e <= 0.0
    assert o[zero].sum() == 0, f"{o[zero].sum():.0f} samples in cells of zero density"
    small = e < 5.0
    bins_o = list(o[~small])
    bins_e = list(e[~small])
    po, pe = o[small].sum(), e[small].sum()
    if pe > 0:
        if pe < 5.0 and bins_e:
            k = int(np.argmin(bins_e))
            bins_o[k] += po
            bins_e[k] += pe
        else:
            bins_o.append(po)
            bins_e.append(pe)
    bins_o, bins_e = np.array(bins_o), np.array(bins_e)
    stat = float(np.sum((bins_o - bins_e) ** 2 / bins_e))
    return float(stats.chi2.sf(stat, len(bins_e) - 1)), stat, len(bins_e)


# ---------------------------------------------------------------- the tracer's samplers in bulk

@njit(cache=True)
def sample_materials(comp, n_comp, wo, u, front):
    """sample_material for each row of u: (wi, the weight's first channel, pdf, delta, ok)
    (also used by test_rough_dielectric.py)."""
    n = u.shape[0]
    wi = np.zeros((n, 3))
    wgt = np.zeros(n)
    pdf = np.zeros(n)
    delta = np.zeros(n, dtype=np.bool_)
    ok = np.zeros(n, dtype=np.bool_)
    w_total = 0.0
    for c in range(n_comp):
        w_total += comp[c, C_WEIGHT]
    for i in range(n):
        w, g, p, d, good = sample_material(comp, 0, n_comp, w_total, (wo[0], wo[1], wo[2]),
                                           u[i, 0], u[i, 1], u[i, 2], front)
        wi[i, 0], wi[i, 1], wi[i, 2] = w[0], w[1], w[2]
        wgt[i] = g[0]
        pdf[i] = p
        delta[i] = d
        ok[i] = good
    return wi, wgt, pdf, delta, ok


@njit(cache=True)
def _eval_pdfs(comp, k, wo, wi):
    out = np.zeros(wi.shape[0])
    for i in range(wi.shape[0]):
        _f, p = eval_lobe(comp, k, (wo[0], wo[1], wo[2]), (wi[i, 0], wi[i, 1], wi[i, 2]), True)
        out[i] = p
    return out


@njit(cache=True)
def _sample_lights(lights, l, tri_v, tri_ng, p, u):
    n = u.shape[0]
    wi = np.zeros((n, 3))
    pdf = np.zeros(n)
    ok = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        w, _dist, _li, pd, _delta, good = sample_light(lights, l, tri_v, tri_ng, (p[0], p[1], p[2]),
                                                       u[i, 0], u[i, 1])
        wi[i, 0], wi[i, 1], wi[i, 2] = w[0], w[1], w[2]
        pdf[i] = pd
        ok[i] = good
    return wi, pdf, ok


@njit(cache=True)
def _mis_pdfs(lights, l, p, wi):
    """The pdf MIS gives a BSDF-sampled direction wi from p that reaches light l (disk or sun)."""
    out = np.zeros(wi.shape[0])
    for i in range(wi.shape[0]):
        _k, pd = hittable_light_emission(lights, l, (p[0], p[1], p[2]), (wi[i, 0], wi[i, 1], wi[i, 2]),
                                         math.inf, True)
        out[i] = pd
    return out


def _lobe(ctype, weight=1.0, alpha=0.5, ior=1.5, schlick=False):
    row = np.zeros(N_COMP_COLS)
    row[C_TYPE] = ctype
    row[1:4] = 1.0
    row[C_RR:C_RB + 1] = 1.0                  # a dielectric's reflection tint
    row[C_WEIGHT] = weight
    row[C_ALPHA] = alpha
    row[C_IOR] = ior
    row[C_SCHLICK] = 1.0 if schlick else 0.0
    return row


def _wo(theta_deg, phi=0.3):
    th = math.radians(theta_deg)
    return np.array([math.sin(th) * math.cos(phi), math.sin(th) * math.sin(phi), math.cos(th)])


def _mixture_pdf(lobes, wo, w):
    """Continuous density of a material's sampled directions: sum_c (w_c / W) pdf_c."""
    total = sum(x[C_WEIGHT] for x in lobes)
    out = np.zeros(len(w))
    for x in lobes:
        if x[C_TYPE] == DIFFUSE:
            out += x[C_WEIGHT] / total * np.where(w[:, 2] > 0, w[:, 2] / np.pi, 0.0)
        elif x[C_TYPE] == GGX:
            out += x[C_WEIGHT] / total * ggx_vndf_pdf(wo, w, x[C_ALPHA])
    return out


def _check_material(lobes, theta_deg, n=N_SAMPLES, seed=0):
    comp = np.array(lobes)
    wo = _wo(theta_deg)
    rng = np.random.default_rng(seed)
    wi, _wgt, pdf, delta, ok = sample_materials(comp, len(lobes), wo, rng.random((n, 3)), True)
    fr = frame([0.0, 0.0, 1.0])
    cont = ok & ~delta
    h, below = histogram(wi[cont], fr, BSDF_V_EDGES, BSDF_PHI_EDGES)
    assert below == 0, f"{below} valid samples below the horizon"
    # The pdf returned with each sample is the mixture's density there (what MIS uses).
    ref = _mixture_pdf(lobes, wo, wi[cont])
    np.testing.assert_allclose(pdf[cont], ref, rtol=1e-7, atol=1e-300)

    def density(v, phi):
        return _mixture_pdf(lobes, wo, directions(v, phi, fr))

    expected = n * cell_integrals(density, BSDF_V_EDGES, BSDF_PHI_EDGES, atol=0.01 / n)
    # Delta lobes (a mirror): an atom of mass w / W at the mirror direction.
    total = sum(x[C_WEIGHT] for x in lobes)
    atoms = sum(x[C_WEIGHT] for x in lobes if x[C_TYPE] == MIRROR) / total
    if atoms:
        mirror = np.array([[-wo[0], -wo[1], wo[2]]])
        np.testing.assert_allclose(wi[ok & delta], np.broadcast_to(mirror, wi[ok & delta].shape), atol=1e-15)
        cell, _ = histogram(mirror, fr, BSDF_V_EDGES, BSDF_PHI_EDGES)
        h += cell * np.sum(ok & delta)
        expected += cell * n * atoms
    # Samples the lobes reject (below the horizon): the rest of the probability.
    obs = np.append(h.ravel(), np.sum(~ok))
    exp = np.append(expected.ravel(), max(0.0, n - expected.sum()))
    assert exp[:-1].sum() <= n * (1 + 1e-4)
    p, stat, dof = chi2_pvalue(obs, exp)
    assert p > SIDAK, (p, stat, dof)
    return expected.sum() / n


# ---------------------------------------------------------------- BSDF cases

@pytest.mark.parametrize("theta", [0.0, 60.0, 89.9])
def test_lambert_sampling_matches_cos_over_pi(theta):
    integral = _check_material([_lobe(DIFFUSE)], theta)
    assert integral == pytest.approx(1.0, abs=2e-4)


GGX_CASES = [(0.05, 0.0), (0.05, 60.0), (0.2, 30.0), (0.2, 85.0), (0.5, 0.0), (0.5, 60.0), (0.5, 89.9),
             (1.0, 30.0), (1.0, 85.0), (1.0, 89.9)]


@pytest.mark.parametrize("alpha,theta", GGX_CASES)
def test_ggx_visible_normal_sampling_matches_its_pdf(alpha, theta):
    _check_material([_lobe(GGX, alpha=alpha)], theta, seed=int(alpha * 100 + theta))


@pytest.mark.parametrize("lobes,theta", [
    ([_lobe(DIFFUSE, 0.5), _lobe(GGX, 0.3, alpha=0.1)], 30.0),
    ([_lobe(DIFFUSE, 0.2), _lobe(GGX, 0.4, alpha=0.05), _lobe(GGX, 0.4, alpha=0.6)], 75.0),
    ([_lobe(DIFFUSE, 0.6), _lobe(MIRROR, 0.4)], 40.0),
])
def test_mixture_sampling_matches_its_pdf(lobes, theta):
    _check_material(lobes, theta, seed=7)


@pytest.mark.parametrize("alpha,theta", [(0.05, 30.0), (0.3, 70.0), (1.0, 89.0)])
def test_ggx_pdf_and_value_match_the_closed_forms(alpha, theta):
    comp = np.array([_lobe(GGX, alpha=alpha)])
    wo = _wo(theta)
    rng = np.random.default_rng(3)
    w = rng.normal(size=(2000, 3))
    w /= np.linalg.norm(w, axis=1)[:, None]
    w[:, 2] = np.abs(w[:, 2])
    np.testing.assert_allclose(_eval_pdfs(comp, 0, wo, w), ggx_vndf_pdf(wo, w, alpha), rtol=1e-9, atol=1e-300)
    f = np.array([eval_lobe(comp, 0, tuple(wo), tuple(x), True)[0][0] for x in w[:200]])
    np.testing.assert_allclose(f, ggx_f_cos(wo, w[:200], alpha), rtol=1e-9, atol=1e-300)


@pytest.mark.parametrize("eta,theta", [(1.5, 0.0), (1.5, 70.0), (1 / 1.5, 30.0), (1 / 1.5, 50.0), (1.33, 89.0)])
def test_smooth_dielectric_chooses_reflection_with_the_fresnel_probability(eta, theta):
    # Delta lobes have no density: the choice is a two-bin chi-square against Fresnel (Born & Wolf),
    # the directions are the mirror and Snell's refraction exactly.
    comp = np.array([_lobe(DIELECTRIC, ior=eta)])
    wo = _wo(theta)
    n = 100_000
    rng = np.random.default_rng(11)
    wi, _wgt, pdf, delta, ok = sample_materials(comp, 1, wo, rng.random((n, 3)), True)
    assert ok.all() and delta.all()
    refl = wi[:, 2] > 0
    F = fresnel_dielectric(wo[2], eta)
    np.testing.assert_allclose(wi[refl], np.broadcast_to([-wo[0], -wo[1], wo[2]], wi[refl].shape), atol=1e-15)
    if F < 1:
        t = wi[~refl]
        np.testing.assert_allclose(np.hypot(t[:, 0], t[:, 1]) * eta, math.sin(math.radians(theta)), atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
        p, stat, dof = chi2_pvalue([refl.sum(), (~refl).sum()], [n * F, n * (1 - F)])
        assert p > SIDAK, (p, F, refl.mean())
        np.testing.assert_allclose(pdf[refl], F, rtol=1e-12)
    else:
        assert refl.all()


# ---------------------------------------------------------------- lights

def _light_table(lights=(), meshes=()):
    mats = [Material("light", [], emission=(1.0, 1.0, 1.0), emission_two_sided=True)]
    s = Scene(camera=Camera(np.eye(4), 2, 2, (-1, 1, -1, 1)), materials=mats, meshes=list(meshes),
              lights=list(lights))
    return flatten_scene(validate_scene(s))


def _check_light(arrays, l, p, axis, ve, expected_fn, n=N_SAMPLES, seed=0):
    rng = np.random.default_rng(seed)
    wi, pdf, ok = _sample_lights(arrays.lights, l, arrays.tri_v, arrays.tri_ng, np.asarray(p, float),
                                 rng.random((n, 2)))
    assert ok.all()
    fr = frame(axis)
    h, outside = histogram(wi, fr, ve)
    assert outside == 0, f"{outside} samples outside the light's cone"
    expected = n * expected_fn(fr)
    assert expected.sum() == pytest.approx(n, rel=2e-4)
    pv, stat, dof = chi2_pvalue(h, expected)
    assert pv > SIDAK, (pv, stat, dof)
    return wi, pdf, fr


def _cone_cells(omc, ve):
    """Exact cell masses of the uniform density 1 / (2 pi omc) on v <= omc."""
    lo, hi = ve[:-1], np.minimum(ve[1:], omc)
    mass_v = np.maximum(0.0, hi - lo) / omc
    return np.outer(mass_v, np.diff(PHI_EDGES) / (2 * np.pi))


@pytest.mark.parametrize("angle", [1e-7, 1e-3, 0.5])
def test_sun_cone_sampling_is_uniform_in_its_cone(angle):
    d = np.array([0.3, -0.2, -0.9])
    a = _light_table([Light("directional", direction=tuple(d), irradiance=(1, 1, 1), angle=angle)])
    h = 0.5 * angle
    omc = 2 * math.sin(h / 2) ** 2                 # 1 - cos h without cancellation
    ve = v_edges(omc * 1.25)
    axis = -d / np.linalg.norm(d)
    wi, pdf, fr = _check_light(a, 0, (0, 0, 0), axis, ve, lambda fr: _cone_cells(omc, ve), seed=1)
    np.testing.assert_allclose(pdf, 1 / (2 * np.pi * omc), rtol=1e-9)
    # MIS sees the same cone and the same density for these directions.
    np.testing.assert_allclose(_mis_pdfs(a.lights, 0, np.zeros(3), wi[:2000]), 1 / (2 * np.pi * omc), rtol=1e-9)


def _disk_cells(dist, radius, ve):
    """Exact cell masses of a disk of radius r at distance D facing the point, sampled by area:
    density D^2 / (pi r^2 cos^3) in solid angle on tan(theta) <= r / D; with c = 1 - v,
    int D^2 / (pi r^2 c^3) dv = D^2 / (2 pi r^2 c^2) + const."""
    v_r = 1 - dist / math.hypot(dist, radius)
    lo, hi = ve[:-1], np.minimum(ve[1:], v_r)
    F = lambda v: dist * dist / (2 * np.pi * radius * radius * (1 - v) ** 2)   # noqa: E731
    mass = np.where(hi > lo, F(hi) - F(lo), 0.0) * 2 * np.pi
    return np.outer(mass, np.diff(PHI_EDGES) / (2 * np.pi))


@pytest.mark.parametrize("kind,radius,dist", [("point", 0.5, 2.0), ("point", 1e-3, 10.0), ("spot", 0.2, 0.3)])
def test_disk_light_sampling_matches_its_pdf(kind, radius, dist):
    centre = np.array([0.2, 0.1, dist])
    light = Light(kind, position=tuple(centre), intensity=(1, 1, 1), radius=radius, direction=(0, 0, -1),
                  cone_angle=1.2)
    p = np.array([0.2, 0.1, 0.0])
    a = _light_table([light])
    ve = v_edges(1.2 * (1 - dist / math.hypot(dist, radius)))
    wi, pdf, fr = _check_light(a, 0, p, centre - p, ve, lambda fr: _disk_cells(dist, radius, ve), seed=2)
    cos = wi @ fr[2]
    np.testing.assert_allclose(pdf, dist ** 2 / (np.pi * radius ** 2 * cos ** 3), rtol=1e-6)
    np.testing.assert_allclose(_mis_pdfs(a.lights, 0, p, wi[:2000]), pdf[:2000], rtol=1e-6)


def _triangle_hits(q, p, w):
    """Where the rays p + t w meet the plane of triangle q: (t, barycentrics b1, b2 along the
    edges q1 - q0 and q2 - q0, |cos| at the triangle, area)."""
    q = np.asarray(q, dtype=float)
    e1, e2 = q[1] - q[0], q[2] - q[0]
    nrm = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(nrm)
    nrm /= np.linalg.norm(nrm)
    dn = w @ nrm
    t = ((q[0] - p) @ nrm) / dn
    x = p + t[:, None] * w - q[0]
    d11, d12, d22 = e1 @ e1, e1 @ e2, e2 @ e2
    x1, x2 = x @ e1, x @ e2
    den = d11 * d22 - d12 * d12
    return t, (d22 * x1 - d12 * x2) / den, (d11 * x2 - d12 * x1) / den, np.abs(dn), area


def girard_solid_angle(p, q0, q1, q2):
    """Solid angle of the triangle q0 q1 q2 seen from p (Girard's theorem)."""
    return girard(np.asarray(p, float), np.array([q0, q1, q2], float))


@pytest.mark.parametrize("mode", ["area", "solid_angle"])
@pytest.mark.parametrize("tri,p", [
    ([[-0.5, -0.4, 1.0], [0.6, -0.3, 1.2], [0.1, 0.7, 0.9]], [0.0, 0.0, 0.0]),
    ([[-2.0, 0.1, 0.3], [2.0, 0.1, 0.3], [0.0, 0.2, 0.31]], [0.0, 0.0, 0.0]),     # skinny, seen obliquely
])
def test_triangle_light_sampling_matches_its_pdf(tri, p, mode):
    # Cells: the solid angles the M^2 congruent sub-triangles of the light subtend at p.  A
    # direction density d^2 / (A cos_l) gives each the probability (A / M^2) / A = 1 / M^2
    # (change of variables dw = cos_l dA / d^2), exactly; the density 1 / Omega (solid-angle
    # sampling) gives it Omega_cell / Omega; a direction missing the triangle fails.
    tri = np.array(tri)
    p = np.array(p, float)
    a = _light_table(meshes=[Mesh("tri", tri, np.array([[0, 1, 2]]), np.zeros(1, dtype=np.int64))])
    assert len(a.lights) == 1
    omega = girard_solid_angle(p, *tri)
    if mode == "area":
        a.lights[:, L_SOLID_ANGLE] = 0.0
    else:
        assert SOLID_ANGLE_MIN < omega < SOLID_ANGLE_MAX
        a.lights[:, L_SA_MIN] = 0.0      # solid angle wherever the exact range allows it
    n, m = N_SAMPLES, 20
    rng = np.random.default_rng(3)
    wi, pdf, ok = _sample_lights(a.lights, 0, a.tri_v, a.tri_ng, p, rng.random((n, 2)))
    assert ok.all()
    t, b1, b2, cos_l, area = _triangle_hits(tri, p, wi)
    tol = 1e-9
    assert np.all((t > 0) & (b1 >= -tol) & (b2 >= -tol) & (b1 + b2 <= 1 + tol)), "direction missing the light"
    i = np.clip(np.floor(m * b1), 0, m - 1).astype(int)
    j = np.clip(np.floor(m * b2), 0, m - 1).astype(int)
    upper = (m * b1 - i) + (m * b2 - j) > 1.0
    cell = np.where(upper, m * m + i * m + j, i * m + j)
    counts = np.bincount(cell, minlength=2 * m * m).astype(float)
    ii, jj = np.divmod(np.arange(m * m), m)
    valid = np.concatenate([ii + jj <= m - 1, ii + jj <= m - 2])      # lower and upper sub-triangles
    assert valid.sum() == m * m and counts[~valid].sum() == 0
    if mode == "area":
        expected = np.full(m * m, n / (m * m))
        density = t * t / (area * cos_l)
    else:
        e1, e2 = (tri[1] - tri[0]) / m, (tri[2] - tri[0]) / m
        cells = []
        for lower in (True, False):
            for i, j in zip(ii, jj):
                if lower and i + j <= m - 1:
                    o = tri[0] + i * e1 + j * e2
                    cells.append(girard_solid_angle(p, o, o + e1, o + e2))
                elif not lower and i + j <= m - 2:
                    o = tri[0] + (i + 1) * e1 + (j + 1) * e2
                    cells.append(girard_solid_angle(p, o, o - e1, o - e2))
        expected = n * np.array(cells) / omega
        assert expected.sum() == pytest.approx(n, rel=1e-9)
        density = np.full(n, 1.0 / omega)
    pv, stat, dof = chi2_pvalue(counts[valid], expected)
    assert pv > SIDAK, (pv, stat, dof)
    # The density returned with each sample, and the one MIS uses for a BSDF ray from p that
    # hits the triangle there, are the same.
    np.testing.assert_allclose(pdf, density, rtol=1e-6)
    mis = [area_light_pdf(a.lights, 0, c, tt * tt, a.tri_v, a.tri_ng, (p[0], p[1], p[2]))
           for c, tt in zip(cos_l[:100], t[:100])]
    np.testing.assert_allclose(mis, pdf[:100], rtol=1e-6)


@njit(cache=True)
def _choose_lights(cdf, u):
    out = np.zeros(u.shape[0], dtype=np.int64)
    for i in range(u.shape[0]):
        out[i] = choose_light(cdf, u[i])
    return out


def test_light_choice_follows_the_power_pmf():
    # NEE picks light l with probability pmf[l] (one number, CDF inversion): a chi-square of the
    # choices against the table's pmf, which is proportional to the lights' power estimates
    # (checked here from their formulas: 4 pi I for a point light, pi R^2 E for a sun with R the
    # scene's bounding radius, luminance x area x pi for a one-sided emitter); a zero-power
    # light is not in the table, and u = 0 and u -> 1 pick the first and the last light.
    tri = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    lights = [Light("point", position=(0, 0, 1), intensity=(1, 1, 1)),
              Light("point", position=(0, 0, 1), intensity=(0, 0, 0)),
              Light("point", position=(0, 0, 2), intensity=(3, 3, 3)),
              Light("directional", direction=(0, 0, -1), irradiance=(2, 2, 2), angle=0.1)]
    mats = [Material("light", [], emission=(5.0, 5.0, 5.0), emission_two_sided=False)]
    s = Scene(camera=Camera(np.eye(4), 2, 2, (-1, 1, -1, 1)), materials=mats,
              meshes=[Mesh("tri", tri, np.array([[0, 1, 2]]), np.zeros(1, dtype=np.int64))], lights=lights)
    a = flatten_scene(validate_scene(s))
    radius = 0.5 * math.hypot(2.0, 1.0)
    power = np.array([5.0 * 1.0 * np.pi, 4 * np.pi * 1.0, 4 * np.pi * 3.0, np.pi * radius ** 2 * 2.0])
    np.testing.assert_allclose(a.lights[:, L_PMF], power / power.sum(), rtol=1e-12)
    n = 400_000
    rng = np.random.default_rng(5)
    picks = _choose_lights(a.light_cdf, rng.random(n))
    counts = np.bincount(picks, minlength=len(a.lights))
    assert len(counts) == len(a.lights)
    pv, stat, dof = chi2_pvalue(counts, n * a.lights[:, L_PMF])
    assert pv > SIDAK, (pv, counts / n, a.lights[:, L_PMF])
    ends = _choose_lights(a.light_cdf, np.array([0.0, np.nextafter(1.0, 0.0)]))
    assert ends.tolist() == [0, len(a.lights) - 1]
