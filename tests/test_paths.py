"""Paths Gamma(xi) by arc length: Theta' = k, Gamma' = (cos Theta, sin Theta), closed forms against
quadrature, sampled paths against the analytic ones, and domain errors."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from activerod.continuum.paths import Circle, PathDomainError, SampledPath, Sinusoid, Spiral, Straight
from activerod.continuum.rod import ParameterError

ZETA, L, NW = 18.5, 1.3, 3


def sampled_sinusoid(n=401, with_slopes=True):
    ref = Sinusoid.with_waves(ZETA, L, NW)
    xi = np.linspace(0.0, L, n)
    dk = ref.k_s(xi) if with_slopes else None
    return SampledPath(xi, ref.k(xi), dk=dk, theta_ref=float(ref.theta(0.0)), origin=tuple(ref.point(0.0)))


PATHS = {
    "straight": (lambda: Straight(theta_ref=0.3, origin=(1.0, -2.0)), (-1.0, 2.0)),
    "circle": (lambda: Circle(0.4, theta_ref=-0.2, origin=(0.5, 0.5)), (0.0, 2.0)),
    "spiral": (lambda: Spiral(8.0, theta_ref=0.1), (0.05, 1.5)),
    "sinusoid": (lambda: Sinusoid.with_waves(ZETA, L, NW), (0.0, 2 * L)),
    "sampled": (sampled_sinusoid, (0.01, L - 0.01)),
}


@pytest.mark.parametrize("name", PATHS)
def test_tangent_angle_derivative_is_curvature(name):
    """The system shall give Theta' = k, k' = k_s, k_s' = k_ss (central differences)."""
    make, (a, b) = PATHS[name]
    p = make()
    xi = np.linspace(a + 0.01, b - 0.01, 97)
    h = 1e-5
    scale = max(1.0, float(np.max(np.abs(p.k(xi)))))
    assert np.max(np.abs((p.theta(xi + h) - p.theta(xi - h)) / (2 * h) - p.k(xi))) < 1e-6 * scale
    ks = p.k_s(xi)
    assert np.max(np.abs((p.k(xi + h) - p.k(xi - h)) / (2 * h) - ks)) < 1e-6 * max(1.0, np.max(np.abs(ks)))
    kss = p.k_ss(xi)
    assert np.max(np.abs((p.k_s(xi + h) - p.k_s(xi - h)) / (2 * h) - kss)) < 1e-5 * max(1.0, np.max(np.abs(kss)))


@pytest.mark.parametrize("name", PATHS)
def test_centreline_is_unit_speed_along_tangent(name):
    """The system shall give Gamma' = (cos Theta, sin Theta), |Gamma'| = 1, and b = e3 x Gamma'."""
    make, (a, b) = PATHS[name]
    p = make()
    xi = np.linspace(a + 0.01, b - 0.01, 97)
    h = 1e-5
    d = (p.point(xi + h) - p.point(xi - h)) / (2 * h)
    th = p.theta(xi)
    assert d.shape == xi.shape + (2,)
    # truncation error of the central difference: h^2 |Gamma_sss|/6, |Gamma_sss| = sqrt(k^4 + k_s^2)
    tol = 1e-8 + h ** 2 * float(np.max(np.sqrt(p.k(xi) ** 4 + p.k_s(xi) ** 2)))
    assert np.max(np.abs(np.hypot(d[:, 0], d[:, 1]) - 1)) < tol
    assert np.max(np.abs(d - np.stack([np.cos(th), np.sin(th)], axis=-1))) < tol
    tg, nm = p.tangent(xi), p.normal(xi)
    assert np.allclose(nm[:, 0], -tg[:, 1], atol=1e-15) and np.allclose(nm[:, 1], tg[:, 0], atol=1e-15)


def quad_point(p, xi0, xi):
    """Gamma(xi) - Gamma(xi0) by adaptive quadrature of (cos Theta, sin Theta)."""
    kw = dict(limit=400, epsabs=1e-13, epsrel=1e-13)
    x = quad(lambda u: math.cos(float(p.theta(u))), xi0, xi, **kw)[0]
    y = quad(lambda u: math.sin(float(p.theta(u))), xi0, xi, **kw)[0]
    return np.array([x, y])


@pytest.mark.parametrize("xi", [0.013, 0.2, 0.71, 1.3, 2.9])
def test_sinusoid_closed_form_point_against_quadrature(xi):
    """The system shall give the Jacobi-Anger Gamma of (path) equal to scipy quad of (Theta) to 1e-11 m."""
    p = Sinusoid.with_waves(ZETA, L, NW)
    assert np.allclose(p.point(0.0), 0.0, atol=1e-15)
    assert np.max(np.abs(p.point(xi) - quad_point(p, 0.0, xi))) < 1e-11
    assert float(p.theta(xi)) == pytest.approx(-ZETA * p.lam * math.cos(xi / p.lam), abs=1e-14)


@pytest.mark.parametrize("xi", [0.05, 0.3, 1.0, 2.5])
def test_spiral_closed_form_point_against_quadrature(xi):
    """The system shall give the spiral's Gamma equal to quad of (Theta) and |Gamma| = xi/sqrt(1+K^2)."""
    p = Spiral(8.0, theta_ref=0.4)
    assert np.max(np.abs(p.point(xi) - p.point(1.0) - quad_point(p, 1.0, xi))) < 1e-11
    assert float(np.hypot(*p.point(xi))) == pytest.approx(xi / math.sqrt(65.0), rel=1e-13)


def test_circle_closed_form_point_against_quadrature():
    """The system shall give a circle of radius R through origin with Theta(0) = theta_ref."""
    p = Circle(0.4, theta_ref=-0.2, origin=(0.5, 0.5))
    for xi in (0.1, 1.0, 3.0):
        assert np.max(np.abs(p.point(xi) - p.point(0.0) - quad_point(p, 0.0, xi))) < 1e-11
    centre = np.array([0.5, 0.5]) + 0.4 * np.array([-math.sin(-0.2), math.cos(-0.2)])
    pts = p.point(np.linspace(0, 5, 50))
    assert np.allclose(np.hypot(*(pts - centre).T), 0.4, rtol=1e-13)


@pytest.mark.parametrize("with_slopes", [True, False])
def test_sampled_path_reproduces_the_analytic_path(with_slopes):
    """The system shall interpolate samples of the sinusoid's k and rebuild its Theta and Gamma by quadrature.

    Error budget (401 samples, h = 3.25e-3 m): cubic interpolation of k errs by ~h^4 max|k''''|/384
    ~ 2e-7 1/m (Hermite); the not-a-knot spline is of the same order. Theta and Gamma inherit it
    integrated over L, hence the 1e-6 bounds."""
    ref = Sinusoid.with_waves(ZETA, L, NW)
    p = sampled_sinusoid(with_slopes=with_slopes)
    xi = np.linspace(0.0, L, 1001)
    assert np.max(np.abs(p.k(xi) - ref.k(xi))) < 1e-5 * ZETA
    assert np.max(np.abs(p.theta(xi) - ref.theta(xi))) < 1e-6
    assert np.max(np.abs(p.point(xi) - ref.point(xi))) < 1e-6


def test_sampled_path_table_is_consistent_with_its_spline():
    """The system shall integrate the sampled k exactly (panels end at the knots): Theta(b) - Theta(a)
    equals the spline's own antiderivative, for the Hermite and the not-a-knot spline."""
    for with_slopes in (True, False):
        p = sampled_sinusoid(n=41, with_slopes=with_slopes)
        for a, b in ((0.123, 1.07), (0.0, L), (0.5, 0.5001)):
            exact = float(p._spline.integrate(a, b))
            assert float(p.theta(b) - p.theta(a)) == pytest.approx(exact, abs=1e-13)


def test_spiral_graded_quadrature_near_the_centre():
    """The system shall integrate k^2 = K^2/xi^2 over [a, a + L] to 1e-12 even for a = 1e-6 m, where
    uniform panels fail (the reason the channel solver asks the path for its rule)."""
    p = Spiral(8.0)
    for a in (1e-6, 1e-3, 0.3):
        b = a + 0.5
        exact = 64.0 * (1 / a - 1 / b)
        x, w = p.quadrature_rule(a, b, 64, 8)
        assert float(np.dot(w, p.k(x) ** 2)) == pytest.approx(exact, rel=1e-12)
    x, w = Sinusoid(1.0, 1.0).quadrature_rule(1e-6, 0.5 + 1e-6, 64, 8)   # the uniform default rule
    assert abs(float(np.dot(w, p.k(x) ** 2)) / (64.0 * (1e6 - 1 / 0.500001)) - 1) > 0.1


def test_domain_errors():
    """The system shall refuse arc lengths outside a path's domain and bad path parameters, naming them."""
    sp = Spiral(8.0)
    for bad in (0.0, -0.1):
        with pytest.raises(PathDomainError, match="xi > 0"):
            sp.k(bad)
        with pytest.raises(PathDomainError):
            sp.point(np.array([0.1, bad]))
    inner = Spiral(8.0, xi_inner=0.1)
    assert inner.xi_min == 0.1
    assert float(inner.k(0.1)) == pytest.approx(80.0)
    with pytest.raises(PathDomainError, match="0.1"):
        inner.k_s(0.05)
    samp = sampled_sinusoid(n=41)
    with pytest.raises(PathDomainError, match="outside the domain"):
        samp.k(L + 0.01)
    with pytest.raises(PathDomainError, match="outside the domain"):
        samp.theta(-0.01)
    for make, name in ((lambda: Spiral(-1.0), "K"), (lambda: Spiral(8.0, xi_inner=-1.0), "xi_inner"),
                       (lambda: Circle(0.0), "R"), (lambda: Sinusoid(18.5, 0.0), "lam"),
                       (lambda: Sinusoid(-1.0, 0.1), "zeta"), (lambda: Sinusoid.with_waves(18.5, L, 0), "n"),
                       (lambda: SampledPath([0.0, 0.2, 0.1], [0.0, 1.0, 2.0]), "xi"),
                       (lambda: SampledPath([0.0, 0.1, 0.2], [0.0, np.nan, 2.0]), "k"),
                       (lambda: Spiral(float("inf")), "K")):
        with pytest.raises(ParameterError, match=f"invalid parameter {name} "):
            make()
