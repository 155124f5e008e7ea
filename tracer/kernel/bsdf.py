"""BSDF lobes: sampling by CDF inversion, evaluation and pdfs, in the local
shading frame (z = shading normal, oriented towards the outgoing direction wo).

Lobe codes (``comp[k, C_TYPE]``):
  DIFFUSE    Lambertian, f = albedo / pi, cosine-weighted sampling (2 numbers).
  GGX        Trowbridge–Reitz microfacet reflection, Smith height-correlated
             masking–shadowing, visible-normal sampling (Heitz, "Sampling the GGX
             Distribution of Visible Normals", JCGT 7(4), 2018) (2 numbers).
  MIRROR     the GGX lobe with alpha < 1e-3, treated as a delta reflection
             (pbrt-v4 "effectively smooth").
  DIELECTRIC smooth glass: Fresnel-weighted choice of reflection or refraction
             with the first number (delta lobe).
  ROUGH_DIELECTRIC  rough glass: GGX microfacet reflection and refraction
             (Walter et al., "Microfacet Models for Refraction through Rough
             Surfaces", EGSR 2007), the microfacet normal drawn from the visible
             normals (2 numbers), reflection or refraction chosen by that
             normal's Fresnel reflectance (a third number, the material's
             component number), as Cycles' ``microfacet_ggx_glass``.
Like the smooth one it leaves out the 1/eta^2 by which radiance changes across
the interface (Cycles' convention, docs/scene-format.md "Refraction and radiance").
Grazing angles and vanishing pdfs return an invalid sample (pdf 0), never NaN.
"""
import math

from numba import njit

from .trig import sin_cos_2pi
from .warps import sample_cosine_hemisphere

DIFFUSE = 0
GGX = 1
MIRROR = 2
DIELECTRIC = 3
ROUGH_DIELECTRIC = 4

# Columns of the component table (C, N_COMP_COLS) float64; C_RR..C_RB: a dielectric's
# reflection tint (C_R..C_B tint its refraction).
C_TYPE, C_R, C_G, C_B, C_WEIGHT, C_ALPHA, C_IOR, C_SCHLICK, C_RR, C_RG, C_RB = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10
# Read by tracer.kernel.textures only (a material with textures): the texture driving the
# lobe's colour and its roughness (-1: none), the lobe's kind before the smooth/rough
# decision (KIND_*; a textured roughness decides it per hit), and 1 where a dielectric's
# reflection tint follows its colour (no reflection_color).
C_TEX_COLOR, C_TEX_ROUGH, C_KIND, C_REFL_FOLLOWS = 11, 12, 13, 14
N_COMP_COLS = 15
KIND_DIFFUSE, KIND_CONDUCTOR, KIND_DIELECTRIC = 0, 1, 2

_JIT = dict(cache=True, nogil=True, inline="always")
INV_PI = 1.0 / math.pi


@njit(**_JIT)
def is_delta(ctype):
    return ctype == MIRROR or ctype == DIELECTRIC


@njit(**_JIT)
def fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance for a wave arriving with cos_i > 0 from the
    side where the relative index (transmitted / incident) is ``eta``.
    Returns (F, cos_t); F = 1 on total internal reflection."""
    sin2_t = (1.0 - cos_i * cos_i) / (eta * eta)
    if sin2_t >= 1.0:
        return 1.0, 0.0
    cos_t = math.sqrt(1.0 - sin2_t)
    r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return 0.5 * (r_par * r_par + r_perp * r_perp), cos_t


@njit(**_JIT)
def _ggx_lambda(w, alpha):
    cos2 = w[2] * w[2]
    if cos2 <= 0.0:
        return 1e300
    tan2 = max(0.0, 1.0 - cos2) / cos2
    return 0.5 * (math.sqrt(1.0 + alpha * alpha * tan2) - 1.0)


@njit(**_JIT)
def _ggx_d(m, alpha):
    a2 = alpha * alpha
    c2 = m[2] * m[2]
    denom = (a2 - 1.0) * c2 + 1.0
    return a2 / (math.pi * denom * denom)


@njit(**_JIT)
def _schlick(f0, cos_h):
    k = 1.0 - cos_h
    k5 = (k * k) * (k * k) * k
    return f0 + (1.0 - f0) * k5


@njit(**_JIT)
def _ggx_fresnel(comp, k, cos_h):
    r, g, b = comp[k, C_R], comp[k, C_G], comp[k, C_B]
    if comp[k, C_SCHLICK] != 0.0:
        return (_schlick(r, cos_h), _schlick(g, cos_h), _schlick(b, cos_h))
    return (r, g, b)


@njit(**_JIT)
def sample_ggx_visible_normal(wo, alpha, u0, u1):
    """Microfacet normal m ~ D_wo(m) (Heitz 2018, Listing 1)."""
    vx = alpha * wo[0]
    vy = alpha * wo[1]
    vz = wo[2]
    inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
    vx *= inv
    vy *= inv
    vz *= inv
    lensq = vx * vx + vy * vy
    if lensq > 0.0:
        il = 1.0 / math.sqrt(lensq)
        t1x, t1y, t1z = -vy * il, vx * il, 0.0
    else:
        t1x, t1y, t1z = 1.0, 0.0, 0.0
    t2x = vy * t1z - vz * t1y
    t2y = vz * t1x - vx * t1z
    t2z = vx * t1y - vy * t1x
    r = math.sqrt(u0)
    sin_phi, cos_phi = sin_cos_2pi(u1)
    p1 = r * cos_phi
    p2 = r * sin_phi
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + p3 * vx
    ny = p1 * t1y + p2 * t2y + p3 * vy
    nz = p1 * t1z + p2 * t2z + p3 * vz
    mx = alpha * nx
    my = alpha * ny
    mz = max(1e-12, nz)
    inv = 1.0 / math.sqrt(mx * mx + my * my + mz * mz)
    return (mx * inv, my * inv, mz * inv)


# ---------------------------------------------------------------- rough dielectric
# Local frame: z = the normal on wo's side, wo.z > 0; eta = n(wi's side when
# refracted) / n(wo's side).  Reflection: half vector h = (wo + wi) / |.|, Jacobian
# dh/dwi = 1 / (4 wo.h).  Refraction: generalized half vector h ~ -(wo + eta wi)
# turned to z > 0 (Walter et al. 2007, eq. 16), Jacobian
# dh/dwi = eta^2 |wi.h| / (wo.h + eta wi.h)^2 (eq. 17).  With G2 = 1 / (1 + Lo + Li)
# (height-correlated Smith, as Cycles' bsdf_G for both) and the visible-normal
# density D_wo(h) = G1(wo) (wo.h) D(h) / wo.z (Heitz 2018, eq. 3):
#   reflection  f cos = F D G2 / (4 wo.z),                 pdf = F D_wo(h) / (4 wo.h)
#   refraction  f cos = (1 - F) D G2 (wo.h) J / wo.z,      pdf = (1 - F) D_wo(h) J
# (J = dh/dwi, F = Fresnel of the microfacet at wo.h): the sample's weight
# f cos / pdf is G2 / G1(wo) either way, tending to the smooth lobe's tint as alpha -> 0.

@njit(**_JIT)
def _refraction_half_vector(wo, wi, eta):
    """Walter's h_t = (wo + eta wi) / |.| turned to the z > 0 side; (0, 0, 0) when it vanishes."""
    hx = wo[0] + eta * wi[0]
    hy = wo[1] + eta * wi[1]
    hz = wo[2] + eta * wi[2]
    hl = math.sqrt(hx * hx + hy * hy + hz * hz)
    if not hl > 0.0:
        return (0.0, 0.0, 0.0)
    if hz < 0.0:
        hl = -hl
    return (hx / hl, hy / hl, hz / hl)


@njit(**_JIT)
def _rough_dielectric_pdf(reflect, f, d, g1, cos_o, cos_i, wo_z, eta):
    """The density of sampling wi (reflected or refracted through the microfacet m):
    F D_wo(m) / (4 wo.m) or (1 - F) D_wo(m) J, with D_wo(m) = G1(wo) (wo.m) D(m) / wo.z
    (the table above); ``cos_o`` = wo.m, ``cos_i`` = wi.m."""
    if reflect:
        return f * g1 * d / (4.0 * wo_z)
    den = cos_o + eta * cos_i
    jac = eta * eta * -cos_i / (den * den)
    return (1.0 - f) * g1 * d * cos_o * jac / wo_z


@njit(**_JIT)
def eval_rough_dielectric(comp, k, wo, wi, eta):
    """f cos and the sampling pdf of the rough dielectric lobe k for (wo, wi)."""
    zero = (0.0, 0.0, 0.0)
    alpha = comp[k, C_ALPHA]
    if wi[2] == 0.0:
        return zero, 0.0
    reflect = wi[2] > 0.0
    if reflect:
        hx = wo[0] + wi[0]
        hy = wo[1] + wi[1]
        hz = wo[2] + wi[2]
        hl = math.sqrt(hx * hx + hy * hy + hz * hz)
        if not hl > 0.0:
            return zero, 0.0
        m = (hx / hl, hy / hl, hz / hl)
    else:
        m = _refraction_half_vector(wo, wi, eta)
    cos_o = wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2]
    cos_i = wi[0] * m[0] + wi[1] * m[1] + wi[2] * m[2]
    # Both directions on the front of the microfacet for a reflection, wi behind it for a refraction.
    if not cos_o > 0.0 or not m[2] > 0.0 or (cos_i > 0.0) != reflect or cos_i == 0.0:
        return zero, 0.0
    f, _cos_t = fresnel_dielectric(cos_o, eta)
    d = _ggx_d(m, alpha)
    lo = _ggx_lambda(wo, alpha)
    li = _ggx_lambda(wi, alpha)
    g2 = 1.0 / (1.0 + lo + li)
    g1 = 1.0 / (1.0 + lo)
    pdf = _rough_dielectric_pdf(reflect, f, d, g1, cos_o, cos_i, wo[2], eta)
    s = pdf * g2 * (1.0 + lo)   # f cos = pdf G2 / G1(wo): the two differ only by the shadowing terms
    if not pdf > 0.0:
        return zero, 0.0
    t0 = C_RR if reflect else C_R
    return (comp[k, t0] * s, comp[k, t0 + 1] * s, comp[k, t0 + 2] * s), pdf


@njit(**_JIT)
def sample_rough_dielectric(comp, k, wo, u0, u1, eta, uc):
    """wi for the rough dielectric lobe k: microfacet normal m ~ D_wo (u0, u1), then
    reflection about m with probability F(wo.m), else refraction through m (uc).
    Returns (wi, weight, pdf, delta = False, valid)."""
    zero = (0.0, 0.0, 0.0)
    alpha = comp[k, C_ALPHA]
    m = sample_ggx_visible_normal(wo, alpha, u0, u1)
    cos_o = wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2]
    if not cos_o > 0.0:
        return zero, zero, 0.0, False, False
    f, cos_t = fresnel_dielectric(cos_o, eta)
    reflect = uc < f
    if reflect:
        wi = (2.0 * cos_o * m[0] - wo[0], 2.0 * cos_o * m[1] - wo[1], 2.0 * cos_o * m[2] - wo[2])
        if not wi[2] > 0.0:
            return wi, zero, 0.0, False, False
    else:
        # Snell through m: wi = -wo / eta + (cos_o / eta - cos_t) m  (pbrt-v4 Refract).
        inv_eta = 1.0 / eta
        c = cos_o * inv_eta - cos_t
        wi = (c * m[0] - wo[0] * inv_eta, c * m[1] - wo[1] * inv_eta, c * m[2] - wo[2] * inv_eta)
        if not wi[2] < 0.0:
            return wi, zero, 0.0, False, False
    d = _ggx_d(m, alpha)
    lo = _ggx_lambda(wo, alpha)
    li = _ggx_lambda(wi, alpha)
    ratio = (1.0 + lo) / (1.0 + lo + li)        # G2 / G1(wo)
    cos_i = wi[0] * m[0] + wi[1] * m[1] + wi[2] * m[2]
    pdf = _rough_dielectric_pdf(reflect, f, d, 1.0 / (1.0 + lo), cos_o, cos_i, wo[2], eta)
    if not pdf > 0.0:
        return wi, zero, 0.0, False, False
    t0 = C_RR if reflect else C_R
    return wi, (comp[k, t0] * ratio, comp[k, t0 + 1] * ratio, comp[k, t0 + 2] * ratio), pdf, False, True


@njit(**_JIT)
def eval_lobe(comp, k, wo, wi, front):
    """f(wo, wi) * cos(theta_i) and the pdf of sampling wi with this lobe, for
    the non-delta lobes (delta lobes return zeros).  wo.z > 0 is assumed;
    ``front``: wo is on the front side (the dielectric's outside)."""
    ctype = comp[k, C_TYPE]
    if ctype == ROUGH_DIELECTRIC:
        return eval_rough_dielectric(comp, k, wo, wi, dielectric_eta(comp, k, front))
    if wi[2] <= 0.0:
        return (0.0, 0.0, 0.0), 0.0
    if ctype == DIFFUSE:
        c = wi[2] * INV_PI
        return (comp[k, C_R] * c, comp[k, C_G] * c, comp[k, C_B] * c), c
    if ctype == GGX:
        alpha = comp[k, C_ALPHA]
        hx = wo[0] + wi[0]
        hy = wo[1] + wi[1]
        hz = wo[2] + wi[2]
        hl = math.sqrt(hx * hx + hy * hy + hz * hz)
        if hl == 0.0:
            return (0.0, 0.0, 0.0), 0.0
        m = (hx / hl, hy / hl, hz / hl)
        cos_h = max(0.0, wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2])
        d = _ggx_d(m, alpha)
        lo = _ggx_lambda(wo, alpha)
        li = _ggx_lambda(wi, alpha)
        g2 = 1.0 / (1.0 + lo + li)
        g1 = 1.0 / (1.0 + lo)
        fr = _ggx_fresnel(comp, k, cos_h)
        s = d * g2 / (4.0 * wo[2])           # f * cos_i without the Fresnel factor
        pdf = g1 * d / (4.0 * wo[2])         # D_wo(m) / (4 wo.m)
        return (fr[0] * s, fr[1] * s, fr[2] * s), pdf
    return (0.0, 0.0, 0.0), 0.0


@njit(**_JIT)
def sample_lobe(comp, k, wo, u0, u1, eta, uc):
    """Sample wi for lobe k.  ``eta`` is the relative index across the surface in
    the direction of transmission (used by the dielectrics only); ``uc`` chooses
    reflection or refraction of ROUGH_DIELECTRIC.

    Returns (wi, weight = f cos / pdf, pdf, delta, valid)."""
    ctype = comp[k, C_TYPE]
    zero = (0.0, 0.0, 0.0)
    if ctype == DIFFUSE:
        wi = sample_cosine_hemisphere(u0, u1)
        z = wi[2]
        if z <= 0.0:
            return wi, zero, 0.0, False, False
        return wi, (comp[k, C_R], comp[k, C_G], comp[k, C_B]), z * INV_PI, False, True
    if ctype == GGX:
        alpha = comp[k, C_ALPHA]
        m = sample_ggx_visible_normal(wo, alpha, u0, u1)
        cos_h = wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2]
        wi = (2.0 * cos_h * m[0] - wo[0], 2.0 * cos_h * m[1] - wo[1], 2.0 * cos_h * m[2] - wo[2])
        if wi[2] <= 0.0 or cos_h <= 0.0:
            return wi, zero, 0.0, False, False
        lo = _ggx_lambda(wo, alpha)
        li = _ggx_lambda(wi, alpha)
        ratio = (1.0 + lo) / (1.0 + lo + li)        # G2 / G1(wo)
        fr = _ggx_fresnel(comp, k, cos_h)
        pdf = _ggx_d(m, alpha) / (4.0 * wo[2] * (1.0 + lo))
        if not pdf > 0.0:
            return wi, zero, 0.0, False, False
        return wi, (fr[0] * ratio, fr[1] * ratio, fr[2] * ratio), pdf, False, True
    if ctype == ROUGH_DIELECTRIC:
        return sample_rough_dielectric(comp, k, wo, u0, u1, eta, uc)
    if ctype == MIRROR:
        wi = (-wo[0], -wo[1], wo[2])
        fr = _ggx_fresnel(comp, k, wo[2])
        return wi, fr, 1.0, True, True
    # DIELECTRIC
    f, cos_t = fresnel_dielectric(wo[2], eta)
    if u0 < f:
        return (-wo[0], -wo[1], wo[2]), (comp[k, C_RR], comp[k, C_RG], comp[k, C_RB]), f, True, True
    inv_eta = 1.0 / eta
    wi = (-wo[0] * inv_eta, -wo[1] * inv_eta, -cos_t)
    return wi, (comp[k, C_R], comp[k, C_G], comp[k, C_B]), 1.0 - f, True, True


@njit(**_JIT)
def dielectric_eta(comp, k, front):
    """Relative index (transmitted side / wo's side) of dielectric lobe k."""
    return comp[k, C_IOR] if front else 1.0 / comp[k, C_IOR]


@njit(**_JIT)
def choice_remainder(comp, first, c, w_total, u):
    """The number u that chose lobe c (``choose_component``) rescaled to [0, 1)
    within c's interval: uniform and independent of the choice, for a second
    decision of the chosen lobe."""
    acc = 0.0
    for cc in range(first, c):
        acc += comp[cc, C_WEIGHT]
    r = (u * w_total - acc) / comp[c, C_WEIGHT]
    return min(max(r, 0.0), 0.9999999999999999)


@njit(**_JIT)
def choose_component(comp, first, n_comp, w_total, u):
    """The lobe of a material (rows first .. first + n_comp - 1, weights > 0 summing
    to w_total) chosen with probability weight / w_total by inverting the CDF with
    u in [0, 1)."""
    uc = u * w_total
    acc = 0.0
    c = first
    for cc in range(first, first + n_comp):
        acc += comp[cc, C_WEIGHT]
        c = cc
        if uc < acc:
            break
    return c


@njit(**_JIT)
def sample_material(comp, first, n_comp, w_total, wo, uc, u0, u1, front):
    """Sample the material's lobes: one is chosen with probability weight / w_total
    (``uc``), then sampled (``u0``, ``u1``); ``front``: wo is on the front side
    (the dielectric's outside).

    Returns (wi, weight, pdf, delta, valid).  weight = w_total f_c cos / pdf_c is
    the one-sample estimate of the whole material's f cos / pdf.  For a non-delta
    lobe ``pdf`` is the density with which the material's non-delta lobes together
    produce wi, sum_c (w_c / w_total) pdf_c(wi) (the BSDF strategy's pdf for MIS);
    for a delta lobe it is that lobe's own discrete probability (a material of
    one lobe: that lobe's pdf, which the sum equals exactly, w / w = 1)."""
    c = choose_component(comp, first, n_comp, w_total, uc) if n_comp > 1 else first
    eta = 1.0
    ctype = comp[c, C_TYPE]
    if ctype == DIELECTRIC or ctype == ROUGH_DIELECTRIC:
        eta = dielectric_eta(comp, c, front)
    if ctype == ROUGH_DIELECTRIC and n_comp > 1:
        uc = choice_remainder(comp, first, c, w_total, uc)
    wi, wgt, pdf, delta, ok = sample_lobe(comp, c, wo, u0, u1, eta, uc)
    if not ok:
        return wi, wgt, 0.0, delta, False
    if not delta and n_comp > 1:
        pmix = 0.0
        for cc in range(first, first + n_comp):
            if is_delta(comp[cc, C_TYPE]):
                continue
            if cc == c:
                pmix += comp[cc, C_WEIGHT] / w_total * pdf
            else:
                _f, pc = eval_lobe(comp, cc, wo, wi, front)
                pmix += comp[cc, C_WEIGHT] / w_total * pc
        pdf = pmix
    return wi, (wgt[0] * w_total, wgt[1] * w_total, wgt[2] * w_total), pdf, delta, True
