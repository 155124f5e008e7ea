"""Integrands of the test bed: exact integrals, Hardy-Krause variations, statistics helpers."""
import math

import numpy as np
import pytest
from scipy import integrate as spi
from scipy.stats import qmc

from tracer.experiments.studies.convergence import error_stats, fit_slope
from tracer.experiments.studies.integrands import INTEGRAND_NAMES, integrand


@pytest.mark.parametrize("name", [n for n in INTEGRAND_NAMES if n != "soft-shadow"])
@pytest.mark.parametrize("dims", [1, 2, 3])
def test_exact_integral_matches_scrambled_sobol(name, dims):
    # Independent check with scipy's scrambled Sobol: 8 randomizations of 2^16 points,
    # the truth must lie within 5 standard errors of their mean.
    f = integrand(name, dims)
    est = [f(qmc.Sobol(dims, seed=s, bits=64).random_base2(16)).mean() for s in range(8)]
    se = np.std(est, ddof=1) / math.sqrt(8)
    assert abs(np.mean(est) - f.exact) <= 5 * se + 1e-12 * abs(f.exact)


@pytest.mark.parametrize("name", ["exp-sum", "genz-gaussian", "genz-product-peak", "genz-oscillatory",
                                  "genz-corner-peak", "genz-continuous"])
def test_exact_integral_2d_quadrature(name):
    f = integrand(name, 2)
    val, err = spi.dblquad(lambda y, x: float(f(np.array([[x, y]]))[0]), 0, 1, 0, 1, epsabs=1e-11, epsrel=1e-11)
    assert f.exact == pytest.approx(val, rel=1e-8, abs=1e-10)


def test_discontinuous_and_shadow_exact_by_polygon_area():
    f = integrand("genz-discontinuous", 2)
    a, u = np.array(f.params["a"]), np.array(f.params["u"])
    # integral over [0,u1] x [0,u2] of exp(a.x)
    assert f.exact == pytest.approx(np.prod(np.expm1(a * u) / a), rel=1e-14)
    g = integrand("soft-shadow", 2)
    # fine midpoint grid: error of an indicator with a straight edge is O(1/m)
    m = 4000
    t = (np.arange(m) + 0.5) / m
    x = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2)
    assert g.exact == pytest.approx(g(x).mean(), abs=2.0 / m)
    assert 0.2 < g.exact < 0.8


def test_disk_volume():
    assert integrand("disk", 2).exact == pytest.approx(math.pi / 4, rel=1e-15)
    assert integrand("disk", 3).exact == pytest.approx(math.pi / 6, rel=1e-15)


def _vitali_grid(f, m):
    # Vitali variation of a 2-D function from alternating sums on an m x m grid (a lower bound
    # that converges for smooth f), plus the 1-D variations on the faces x=1, y=1.
    # grid lines through the peaks/kinks u_j, where the variation is attained
    u = f.params.get("u", [0.5, 0.5])
    tx = np.union1d(np.linspace(0, 1, m + 1), [u[0]])
    ty = np.union1d(np.linspace(0, 1, m + 1), [u[1]])
    X, Y = np.meshgrid(tx, ty, indexing="ij")
    v = f(np.stack([X.ravel(), Y.ravel()], 1)).reshape(tx.size, ty.size)
    vit = np.abs(v[1:, 1:] - v[:-1, 1:] - v[1:, :-1] + v[:-1, :-1]).sum()
    face_x = np.abs(np.diff(v[:, -1])).sum()
    face_y = np.abs(np.diff(v[-1, :])).sum()
    return vit + face_x + face_y


@pytest.mark.parametrize("name", ["exp-sum", "genz-gaussian", "genz-product-peak", "genz-continuous"])
def test_hardy_krause_variation_of_products(name):
    f = integrand(name, 2)
    assert f.variation == pytest.approx(_vitali_grid(f, 2000), rel=2e-3)


def test_exp_sum_variation_closed_form():
    e = math.e
    assert integrand("exp-sum", 2).variation == pytest.approx((3 * e - 1) * (e - 1), rel=1e-14)


@pytest.mark.parametrize("kwargs, message", [
    (dict(name="nope", dims=2), "unknown integrand 'nope'; valid: exp-sum"),
    (dict(name="exp-sum", dims=0), "--dims must be an integer >= 1, got 0"),
    (dict(name="soft-shadow", dims=3), "soft-shadow is 2-dimensional"),
    (dict(name="genz-gaussian", dims=2, a=-1.0), "parameter a must be finite and > 0"),
    (dict(name="genz-gaussian", dims=2, u=1.5), "parameter u must lie in [0, 1]"),
    (dict(name="disk", dims=2, a=1.0), "takes no parameters a/u"),
])
def test_integrand_errors(kwargs, message):
    with pytest.raises(ValueError) as exc:
        integrand(**kwargs)
    assert message in str(exc.value)


def test_integrand_shape_check():
    with pytest.raises(ValueError, match=r"expects points of shape \(n, 2\)"):
        integrand("exp-sum", 2)(np.zeros((4, 3)))


def test_fit_slope_exact_power_law():
    n = 2.0 ** np.arange(4, 12)
    fit = fit_slope(n, 3.0 * n ** -0.75)
    assert fit.slope == pytest.approx(-0.75, abs=1e-12)
    assert fit.intercept == pytest.approx(math.log(3.0), abs=1e-12)
    assert fit.slope_ci[0] == pytest.approx(-0.75, abs=1e-9) and fit.slope_ci[1] == pytest.approx(-0.75, abs=1e-9)
    assert fit.n_for(3.0 * 1024 ** -0.75) == pytest.approx(1024, rel=1e-9)


def test_fit_slope_ci_coverage_on_noisy_lines():
    # 95% intervals from residuals must cover the true slope in about 95% of 400 noisy fits.
    rng = np.random.default_rng(1)
    n = 2.0 ** np.arange(6, 15)
    cover = 0
    for _ in range(400):
        fit = fit_slope(n, n ** -1.0 * np.exp(rng.normal(0, 0.2, n.size)))
        cover += fit.slope_ci[0] <= -1.0 <= fit.slope_ci[1]
    assert 0.91 <= cover / 400 <= 0.99


def test_fit_slope_errors_and_exclusions():
    with pytest.raises(ValueError, match="two or more distinct sample counts"):
        fit_slope([4, 4], [0.1, 0.2])
    fit = fit_slope([1, 2, 4, 8], [1.0, 0.0, 0.5, float('nan')])
    assert fit.excluded == [2.0, 8.0] and fit.points == 2


def test_error_stats_bias_and_rmse():
    est = np.array([1.0, 2.0, 3.0, 4.0])
    s = error_stats(est, 2.0)
    assert s.rmse == pytest.approx(math.sqrt((1 + 0 + 1 + 4) / 4))
    assert s.bias == pytest.approx(0.5)
    assert s.bias_se == pytest.approx(np.std(est, ddof=1) / 2)
    assert s.rmse_ci[0] < s.rmse < s.rmse_ci[1]
