"""The rough dielectric lobe (GGX microfacet reflection and refraction, Walter et
al., "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007; the
microfacet normal from the visible normals, Heitz, JCGT 7(4), 2018; reflection
or refraction chosen by the microfacet's Fresnel reflectance, as Cycles'
``microfacet_ggx_glass``).

The densities and values are written here from the papers' definitions,
independently of the tracer (eta = n on wi's side when refracted / n on wo's side):

  reflection  h = (wo + wi) / |.|, pdf = F(wo.h) G1(wo) D(h) / (4 wo.z),
              f cos = F D G2 / (4 wo.z)
  refraction  h = (wo + eta wi) / |.| (z > 0), J = eta^2 |wi.h| / (wo.h + eta wi.h)^2,
              pdf = (1 - F) G1(wo) (wo.h) D(h) J / wo.z,  f cos = (1 - F) D G2 (wo.h) J / wo.z

with G2 = 1 / (1 + Lambda_o + Lambda_i) and Fresnel from Born & Wolf.  Tests:
chi-square of the sampled directions over the whole sphere against that density
(the design of test_bsdf_chi2.py, from outside and inside the glass, several
roughnesses and angles, and in a mixture); the returned pdfs and values against
the closed forms point by point; the directional albedo (reflected and
transmitted) by quadrature in the microfacet normal against the mean of the sample
weights, at most 1, and tending to the smooth interface's Fresnel split
R = F(cos theta), T = 1 - F as the roughness goes to 0.
"""
import math
import warnings

import numpy as np
import pytest

import tracer  # noqa: F401  (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.kernel.bsdf import (C_ALPHA, C_IOR, C_RB, C_RR, C_TYPE, C_WEIGHT, DIFFUSE, N_COMP_COLS,  # noqa: E402
                                DIELECTRIC, ROUGH_DIELECTRIC, eval_lobe, sample_material)

from test_bsdf_chi2 import (cell_integrals, chi2_pvalue, directions, fresnel_dielectric, frame, ggx_d,  # noqa: E402
                            ggx_lambda, histogram, sample_materials)

N_SAMPLES = 200_000
ALPHA = 0.01
N_THETA, N_PHI = 60, 80            # the whole sphere in 3-degree x 4.5-degree cells; the horizon is an edge
V_EDGES = 1.0 - np.cos(np.linspace(0.0, np.pi, N_THETA + 1))
V_EDGES[N_THETA // 2] = 1.0
V_EDGES[-1] = 2.0
PHI_EDGES = np.linspace(0.0, 2 * np.pi, N_PHI + 1)

# (alpha, theta of wo in degrees, ior, front): from outside (eta = ior) and inside (eta = 1 / ior),
# inside also beyond the critical angle (41.8 degrees for 1.5), where part of the microfacets reflect totally.
CASES = [(0.1, 30.0, 1.5, True), (0.3, 0.0, 1.5, True), (0.3, 70.0, 1.5, True), (0.7, 45.0, 1.5, True),
         (1.0, 85.0, 1.5, True), (0.2, 60.0, 1.33, True),
         (0.1, 20.0, 1.5, False), (0.3, 30.0, 1.5, False), (0.3, 60.0, 1.5, False), (0.7, 80.0, 1.5, False),
         (0.5, 10.0, 1.33, False)]
N_CASES = len(CASES) + 2           # and two mixtures
SIDAK = 1.0 - (1.0 - ALPHA) ** (1.0 / N_CASES)


# ---------------------------------------------------------------- closed forms (numpy, from the papers)

def _fresnel(c, eta):
    return np.array([fresnel_dielectric(float(x), eta) for x in np.atleast_1d(c)])


def rough_dielectric(wo, wi, alpha, eta):
    """(pdf, f cos) of the rough dielectric at directions wi (N, 3), wo.z > 0."""
    wi = np.atleast_2d(wi)
    refl = wi[:, 2] > 0
    h = np.where(refl[:, None], wo + wi, wo + eta * wi)
    hl = np.linalg.norm(h, axis=1, keepdims=True)
    h = h / np.where(hl > 0, hl, 1.0)
    h = np.where(h[:, 2:3] < 0, -h, h)
    cos_o = h @ wo
    cos_i = np.sum(wi * h, axis=1)
    ok = (hl[:, 0] > 0) & (cos_o > 0) & (h[:, 2] > 0) & np.where(refl, cos_i > 0, cos_i < 0) & (wi[:, 2] != 0)
    F = np.where(ok, _fresnel(np.where(ok, cos_o, 1.0), eta), 0.0)
    d = ggx_d(h[:, 2], alpha)
    lo = ggx_lambda(wo[2], alpha)
    li = ggx_lambda(np.abs(wi[:, 2]), alpha)
    g1, g2 = 1 / (1 + lo), 1 / (1 + lo + li)
    den = cos_o + eta * cos_i
    jac = eta * eta * np.abs(cos_i) / np.where(den != 0, den * den, 1.0)
    pdf = np.where(refl, F * g1 * d / (4 * wo[2]), (1 - F) * g1 * cos_o * d * jac / wo[2])
    fcos = np.where(refl, F * d * g2 / (4 * wo[2]), (1 - F) * d * g2 * cos_o * jac / wo[2])
    return np.where(ok, pdf, 0.0), np.where(ok, fcos, 0.0)


def albedo_by_quadrature(cos_o, alpha, eta):
    """(R, T): the directional albedo int f cos dw_i over the reflected and the transmitted
    directions, by quadrature over the microfacet normal h: tan^2(theta_h) = alpha^2 u / (1 - u)
    turns D(h) h.z dw_h into du dphi / (2 pi), and dw_i = |dwi/dh| dw_h with the Jacobians above,
    so R = int F G2 (wo.h) / (wo.z h.z) over the h whose reflection stays above the surface, T
    likewise with 1 - F and the refraction below it (scipy.integrate.quad in u, a 2048-point
    midpoint rule in phi)."""
    from scipy import integrate
    wo = np.array([math.sqrt(max(0.0, 1 - cos_o * cos_o)), 0.0, cos_o])
    phi = (np.arange(2048) + 0.5) / 2048 * 2 * np.pi
    lo = float(ggx_lambda(cos_o, alpha))

    def parts(u):
        t2 = alpha * alpha * u / (1 - u)
        hz = 1 / math.sqrt(1 + t2)
        hs = math.sqrt(max(0.0, 1 - hz * hz))
        h = np.stack([hs * np.cos(phi), hs * np.sin(phi), np.full_like(phi, hz)], axis=1)
        c = h @ wo
        vis = c > 0
        F = _fresnel(np.where(vis, c, 1.0), eta)
        wr = 2 * c[:, None] * h - wo
        s2 = (1 - c * c) / (eta * eta)
        ct = np.sqrt(np.maximum(0.0, 1 - s2))
        wt = (c / eta - ct)[:, None] * h - wo / eta
        base = np.where(vis, c / (cos_o * hz), 0.0)
        g2r = 1 / (1 + lo + ggx_lambda(np.abs(wr[:, 2]), alpha))
        g2t = 1 / (1 + lo + ggx_lambda(np.abs(wt[:, 2]), alpha))
        r = np.where(wr[:, 2] > 0, F * g2r * base, 0.0)
        t = np.where((wt[:, 2] < 0) & (s2 < 1), (1 - F) * g2t * base, 0.0)
        return float(r.mean()), float(t.mean())

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        R = integrate.quad(lambda u: parts(u)[0], 0.0, 1.0, limit=200, epsabs=1e-9, epsrel=1e-8)[0]
        T = integrate.quad(lambda u: parts(u)[1], 0.0, 1.0, limit=200, epsabs=1e-9, epsrel=1e-8)[0]
    return R, T


# ---------------------------------------------------------------- the tracer in bulk

@njit(cache=True)
def _eval(comp, k, wo, wi, front):
    n = wi.shape[0]
    f = np.zeros(n)
    pdf = np.zeros(n)
    for i in range(n):
        fc, p = eval_lobe(comp, k, (wo[0], wo[1], wo[2]), (wi[i, 0], wi[i, 1], wi[i, 2]), front)
        f[i] = fc[0]
        pdf[i] = p
    return f, pdf


def _row(ctype, weight=1.0, alpha=0.3, ior=1.5):
    row = np.zeros(N_COMP_COLS)
    row[C_TYPE] = ctype
    row[1:4] = 1.0
    row[C_RR:C_RB + 1] = 1.0                  # a dielectric's reflection tint
    row[C_WEIGHT] = weight
    row[C_ALPHA] = alpha
    row[C_IOR] = ior
    return row


def _wo(theta_deg, phi=0.3):
    th = math.radians(theta_deg)
    return np.array([math.sin(th) * math.cos(phi), math.sin(th) * math.sin(phi), math.cos(th)])


def _density(lobes, wo, front, w):
    """The material's density of sampled directions: sum_c (w_c / W) pdf_c."""
    total = sum(x[C_WEIGHT] for x in lobes)
    out = np.zeros(len(w))
    for x in lobes:
        if x[C_TYPE] == DIFFUSE:
            out += x[C_WEIGHT] / total * np.where(w[:, 2] > 0, w[:, 2] / np.pi, 0.0)
        else:
            eta = x[C_IOR] if front else 1 / x[C_IOR]
            out += x[C_WEIGHT] / total * rough_dielectric(wo, w, x[C_ALPHA], eta)[0]
    return out


def _check(lobes, theta, front, seed, n=N_SAMPLES):
    comp = np.array(lobes)
    wo = _wo(theta)
    rng = np.random.default_rng(seed)
    wi, _wgt, pdf, delta, ok = sample_materials(comp, len(lobes), wo, rng.random((n, 3)), front)
    assert not delta.any()
    fr = frame([0.0, 0.0, 1.0])
    h, outside = histogram(wi[ok], fr, V_EDGES, PHI_EDGES)
    assert outside == 0
    # The pdf returned with each sample is the density there (what MIS uses).
    np.testing.assert_allclose(pdf[ok], _density(lobes, wo, front, wi[ok]), rtol=1e-7, atol=1e-300)
    expected = n * cell_integrals(lambda v, p: _density(lobes, wo, front, directions(v, p, fr)), V_EDGES,
                                  PHI_EDGES, atol=0.01 / n)
    # Rejected samples (a reflection below the surface, a refraction above it): the rest of the probability.
    obs = np.append(h.ravel(), np.sum(~ok))
    exp = np.append(expected.ravel(), max(0.0, n - expected.sum()))
    assert exp[:-1].sum() <= n * (1 + 1e-4)
    p, stat, dof = chi2_pvalue(obs, exp)
    assert p > SIDAK, (p, stat, dof)
    # Both sides are sampled, in the expected proportion (each side's mass to 1e-3, or 5 standard errors).
    below = float(np.sum(wi[ok][:, 2] < 0)) / n
    mass_below = expected[N_THETA // 2:].sum() / n
    assert abs(below - mass_below) < 5 * math.sqrt(mass_below * (1 - mass_below) / n) + 1e-3
    return p


@pytest.mark.parametrize("alpha,theta,ior,front", CASES)
def test_rough_dielectric_sampling_matches_its_pdf(alpha, theta, ior, front):
    _check([_row(ROUGH_DIELECTRIC, alpha=alpha, ior=ior)], theta, front, seed=int(alpha * 100 + theta))


@pytest.mark.parametrize("lobes,theta,front", [
    ([_row(DIFFUSE, 0.4), _row(ROUGH_DIELECTRIC, 0.6, alpha=0.25)], 40.0, True),
    ([_row(ROUGH_DIELECTRIC, 0.5, alpha=0.6, ior=1.33), _row(DIFFUSE, 0.2)], 65.0, False),
])
def test_rough_dielectric_in_a_mixture_matches_its_pdf(lobes, theta, front):
    # The component number chooses the lobe, and its remainder reflection or refraction.
    _check(lobes, theta, front, seed=5)


@pytest.mark.parametrize("alpha,theta,ior,front", [(0.05, 30.0, 1.5, True), (0.4, 75.0, 1.5, True),
                                                    (0.4, 50.0, 1.5, False), (0.9, 20.0, 1.33, False)])
def test_rough_dielectric_pdf_value_and_weight_match_the_closed_forms(alpha, theta, ior, front):
    comp = np.array([_row(ROUGH_DIELECTRIC, alpha=alpha, ior=ior)])
    wo = _wo(theta)
    eta = ior if front else 1 / ior
    rng = np.random.default_rng(9)
    w = rng.normal(size=(4000, 3))
    w /= np.linalg.norm(w, axis=1)[:, None]
    f, pdf = _eval(comp, 0, wo, w, front)
    ref_pdf, ref_f = rough_dielectric(wo, w, alpha, eta)
    assert np.sum(ref_pdf > 0) > 1000
    np.testing.assert_allclose(pdf, ref_pdf, rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose(f, ref_f, rtol=1e-9, atol=1e-300)
    # The sample's weight is f cos / pdf at the sampled direction.
    wi, wgt, spdf, _d, ok = sample_materials(comp, 1, wo, rng.random((4000, 3)), front)
    sp, sf = rough_dielectric(wo, wi[ok], alpha, eta)
    np.testing.assert_allclose(spdf[ok], sp, rtol=1e-7)
    np.testing.assert_allclose(wgt[ok], sf / sp, rtol=1e-7)


@pytest.mark.parametrize("alpha,cos_o,ior,front", [(0.5, 1.0, 1.5, True), (0.2, 0.4, 1.5, True),
                                                   (0.8, 0.7, 1.33, True), (0.3, 0.9, 1.5, False),
                                                   (0.6, 0.5, 1.5, False)])
def test_rough_dielectric_albedo_is_at_most_one_and_sampled_without_bias(alpha, cos_o, ior, front):
    # R + T by quadrature of the closed form is <= 1 (single scattering loses what the
    # masking-shadowing removes), and the mean sample weights over the reflected and the
    # transmitted samples estimate R and T (within 4 standard errors).
    eta = ior if front else 1 / ior
    R, T = albedo_by_quadrature(cos_o, alpha, eta)
    assert 0 < R and 0 < T and R + T <= 1 + 1e-7, (R, T)
    comp = np.array([_row(ROUGH_DIELECTRIC, alpha=alpha, ior=ior)])
    wo = np.array([math.sqrt(1 - cos_o * cos_o), 0.0, cos_o])
    n = 400_000
    wi, wgt, _pdf, _d, ok = sample_materials(comp, 1, wo, np.random.default_rng(4).random((n, 3)), front)
    for est, ref in ((np.where(ok & (wi[:, 2] > 0), wgt, 0.0), R), (np.where(ok & (wi[:, 2] < 0), wgt, 0.0), T)):
        se = est.std(ddof=1) / math.sqrt(n)
        assert abs(est.mean() - ref) < 4 * se + 1e-9, (est.mean(), ref, se)


@pytest.mark.parametrize("theta,ior,front", [(0.0, 1.5, True), (60.0, 1.5, True), (80.0, 1.33, True),
                                             (30.0, 1.5, False), (35.0, 1.5, False), (55.0, 1.5, False)])
def test_rough_dielectric_tends_to_the_smooth_fresnel_split(theta, ior, front):
    # As alpha -> 0, R -> F(cos theta) and T -> 1 - F (Born & Wolf; beyond the critical angle
    # of 41.8 degrees inside glass, F = 1): within 2 alpha at alpha = 0.01 and 0.001, and the
    # distance shrinks with alpha.
    eta = ior if front else 1 / ior
    cos_o = math.cos(math.radians(theta))
    F = fresnel_dielectric(cos_o, eta)
    errs = []
    for alpha in (0.1, 0.01, 0.001):
        R, T = albedo_by_quadrature(cos_o, alpha, eta)
        errs.append(abs(R - F) + abs(T - (1 - F)))
        if alpha < 0.05:
            assert errs[-1] < 2 * alpha, (alpha, R, T, F)
    assert errs[2] < errs[1] < errs[0], errs
    # The tracer's lobe: the mean sample weights over each side at alpha = 0.01.
    comp = np.array([_row(ROUGH_DIELECTRIC, alpha=0.01, ior=ior)])
    wo = np.array([math.sqrt(1 - cos_o * cos_o), 0.0, cos_o])
    n = 200_000
    wi, wgt, _pdf, _d, ok = sample_materials(comp, 1, wo, np.random.default_rng(6).random((n, 3)), front)
    for est, ref in ((np.where(ok & (wi[:, 2] > 0), wgt, 0.0), F), (np.where(ok & (wi[:, 2] < 0), wgt, 0.0), 1 - F)):
        se = est.std(ddof=1) / math.sqrt(n)
        assert abs(est.mean() - ref) < 0.02 + 4 * se, (est.mean(), ref, se)


@njit(cache=True)
def _eval_rgb(comp, wo, wi, front):
    out = np.zeros((wi.shape[0], 3))
    for i in range(wi.shape[0]):
        fc, _p = eval_lobe(comp, 0, (wo[0], wo[1], wo[2]), (wi[i, 0], wi[i, 1], wi[i, 2]), front)
        out[i, 0], out[i, 1], out[i, 2] = fc[0], fc[1], fc[2]
    return out


@njit(cache=True)
def _sample_rgb(comp, wo, u, front):
    wi = np.zeros((u.shape[0], 3))
    wgt = np.zeros((u.shape[0], 3))
    ok = np.zeros(u.shape[0], dtype=np.bool_)
    for i in range(u.shape[0]):
        w, g, _p, _d, good = sample_material(comp, 0, 1, comp[0, C_WEIGHT], (wo[0], wo[1], wo[2]), u[i, 0],
                                             u[i, 1], u[i, 2], front)
        wi[i, 0], wi[i, 1], wi[i, 2] = w[0], w[1], w[2]
        wgt[i, 0], wgt[i, 1], wgt[i, 2] = g[0], g[1], g[2]
        ok[i] = good
    return wi, wgt, ok


@pytest.mark.parametrize("alpha,front", [(0.3, True), (0.3, False), (0.0, True), (0.0, False)])
def test_reflection_and_refraction_take_their_own_tints(alpha, front):
    """Principled transmission (Cycles): the refraction tinted by C_R..C_B, the reflection by
    C_RR..C_RB; each channel is the untinted closed form (or weight) times its tint."""
    refract, reflect = np.array([0.5, 0.7, 0.9]), np.array([0.2, 0.4, 1.0])
    row = _row(ROUGH_DIELECTRIC if alpha > 0 else DIELECTRIC, alpha=alpha, ior=1.5)
    row[1:4], row[C_RR:C_RB + 1] = refract, reflect
    comp = np.array([row])
    wo = _wo(40.0)
    rng = np.random.default_rng(4)
    wi, wgt, ok = _sample_rgb(comp, wo, rng.random((3000, 3)), front)
    up = wi[ok, 2] > 0
    assert 50 < up.sum() < ok.sum() - 50                       # both kinds of event sampled
    tint = np.where(up[:, None], reflect, refract)
    if alpha > 0:
        eta = 1.5 if front else 1 / 1.5
        sp, sf = rough_dielectric(wo, wi[ok], alpha, eta)
        np.testing.assert_allclose(wgt[ok], (sf / sp)[:, None] * tint, rtol=1e-7)
        w = rng.normal(size=(3000, 3))
        w /= np.linalg.norm(w, axis=1)[:, None]
        _rp, rf = rough_dielectric(wo, w, alpha, eta)
        f = _eval_rgb(comp, wo, w, front)
        np.testing.assert_allclose(f, rf[:, None] * np.where(w[:, 2:] > 0, reflect, refract), rtol=1e-8,
                                   atol=1e-300)
    else:
        np.testing.assert_array_equal(wgt[ok], tint)           # a delta lobe's weight is its tint
