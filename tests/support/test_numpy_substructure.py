"""Self-tests of the NumPy substructure oracle, on synthetic polynomial modes.

The modes are random cubic polynomials in s = y/l (not the project's modes), so these tests do
not depend on ``derivation/``; M_FEM is built from its formula ρA h/6 [[2, 1], [1, 2]].
"""

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from .numpy_substructure import (
    N_SECTION,
    ContactorDisk,
    constraint_hessian,
    constraint_jacobian,
    constraint_terms,
    constraints,
    disk_mass_matrix,
    distributed_load,
    distributed_load_jacobian,
    gauss_integral,
    kinetic_energy,
    linear_element_mass,
    mass_matrix,
    mass_product_jacobian,
    modes_from_functions,
    nodal_positions,
    nodal_velocities,
    quadratic_velocity_forces,
    quadratic_velocity_jacobians,
    velocity_matrix,
)

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
CASES = settings(derandomize=True, max_examples=15, deadline=None)

LENGTH = 1.7  # m
RHO_A = 0.3  # kg/m
RHO_J = 0.05  # kg m
N_ELEMENTS = 5
N_A = 8
DEGREE = 3  # polynomial degree of the synthetic modes in s
GAUSS_POINTS = DEGREE + 1  # Gauss is exact to degree 2·GAUSS_POINTS − 1 ≥ deg ΘᵀΘ


def moderate_floats(low, high):
    """Floats in [low, high] rounded to 1e-9, so no subnormal underflows (np.seterr raise)."""
    return st.floats(min_value=low, max_value=high).map(lambda z: round(z, 9))


def graded_nodes():
    """A non-uniform mesh y_j = l (j/m)^1.3 of the substructure, m."""
    return LENGTH * np.linspace(0.0, 1.0, N_ELEMENTS + 1) ** 1.3


def synthetic_substructure(rng):
    """Modes with random cubic Φ(s), Θ(s), on a graded mesh; returns (modes, Φ, Θ)."""
    shape_coeffs = rng.normal(size=(DEGREE + 1, 3, N_A))
    twist_coeffs = rng.normal(size=(DEGREE + 1, N_A))

    def shapes_at(s):
        return sum(c * s**k for k, c in enumerate(shape_coeffs))

    def twist_at(s):
        return sum(c * s**k for k, c in enumerate(twist_coeffs))

    modes = modes_from_functions(
        length=LENGTH,
        node_y=graded_nodes(),
        rho_A=RHO_A,
        rho_J=RHO_J,
        shapes_at=shapes_at,
        twist_at=twist_at,
        n_points=GAUSS_POINTS,
    )
    return modes, shapes_at, twist_at


def section(r, A):
    """p = [r, u, v, w] from a point and a rotation matrix with columns u, v, w."""
    return np.concatenate([r, A.T.ravel()])


def random_state(rng):
    """x with a random rotated frame and small random amplitudes, and a random ẋ."""
    A = Rotation.random(random_state=rng).as_matrix()
    x = np.concatenate([section(rng.normal(size=3), A), 0.1 * rng.normal(size=N_A)])
    return x, rng.normal(size=x.size)


def central_gradient(fun, z, h=1e-3):
    """Central-difference gradient of a scalar function; exact for quadratics up to rounding."""
    step = h * np.eye(z.size)
    return np.array([(fun(z + e) - fun(z - e)) / (2 * h) for e in step])


def central_jacobian(fun, z, h=1e-3):
    """Central-difference Jacobian (columns) of a vector function."""
    step = h * np.eye(z.size)
    return np.stack([(fun(z + e) - fun(z - e)) / (2 * h) for e in step], axis=-1)


@CASES
@given(seed=SEEDS)
def test_velocity_matrix_is_the_nodal_position_jacobian(seed):
    rng = np.random.default_rng(seed)
    modes, _, _ = synthetic_substructure(rng)
    x, xd = random_state(rng)
    B = velocity_matrix(modes, x)
    jac = central_jacobian(lambda z: nodal_positions(modes, z).ravel(), x)
    np.testing.assert_allclose(B, jac, atol=1e-9)
    np.testing.assert_allclose(B @ xd, nodal_velocities(modes, x, xd).ravel(), atol=1e-12)


@CASES
@given(seed=SEEDS)
def test_quadratic_form_equals_nodal_sum_plus_rotary_energy(seed):
    rng = np.random.default_rng(seed)
    modes, _, _ = synthetic_substructure(rng)
    x, xd = random_state(rng)
    M = mass_matrix(modes, x)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    np.testing.assert_allclose(0.5 * xd @ M @ xd, kinetic_energy(modes, x, xd), rtol=1e-12)


@CASES
@given(seed=SEEDS)
def test_rotary_energy_matches_adaptive_quadrature_of_spin_rate(seed):
    rng = np.random.default_rng(seed)
    modes, _, twist_at = synthetic_substructure(rng)
    x, xd = random_state(rng)
    no_rotary = replace(modes, rho_J=0.0)
    t_rot = kinetic_energy(modes, x, xd) - kinetic_energy(no_rotary, x, xd)
    u, w, ud, wd = x[3:6], x[9:12], xd[3:6], xd[9:12]
    frame_spin = 0.5 * (u @ wd - w @ ud)

    def spin_square(y):
        return (frame_spin + twist_at(y / LENGTH) @ xd[N_SECTION:]) ** 2

    expected = 0.5 * RHO_J * quad(spin_square, 0.0, LENGTH, epsabs=0.0, epsrel=1e-13)[0]
    np.testing.assert_allclose(t_rot, expected, rtol=1e-11)


@CASES
@given(seed=SEEDS)
def test_quadratic_velocity_forces_follow_from_lagrange(seed):
    """Q_v = −(d/dt ∂T/∂ẋ − ∂T/∂x) at ẍ = 0; T is quadratic in x and in ẋ, so differences
    are exact up to rounding."""
    rng = np.random.default_rng(seed)
    modes, _, _ = synthetic_substructure(rng)
    x, xd = random_state(rng)
    h = 1e-3

    def momentum(z):
        return central_gradient(lambda zd: kinetic_energy(modes, z, zd), xd)

    momentum_rate = (momentum(x + h * xd) - momentum(x - h * xd)) / (2 * h)
    dT_dx = central_gradient(lambda z: kinetic_energy(modes, z, xd), x)
    expected = -(momentum_rate - dT_dx)
    Q = quadratic_velocity_forces(modes, x, xd)
    np.testing.assert_allclose(Q, expected, atol=1e-7 * np.abs(expected).max())


@CASES
@given(seed=SEEDS)
def test_rigid_undeformed_motion_has_the_energy_of_a_rigid_line(seed):
    """v(y) = v₀ + ω × (y v̂): T = ½ρA(l|v₀|² + l² v₀·(ω×v̂) + l³/3 |ω×v̂|²) + ½ρJ l (ω·v̂)²."""
    rng = np.random.default_rng(seed)
    modes, _, _ = synthetic_substructure(rng)
    A = Rotation.random(random_state=rng).as_matrix()
    v0, omega = rng.normal(size=3), rng.normal(size=3)
    x = np.concatenate([section(rng.normal(size=3), A), np.zeros(N_A)])
    xd = np.concatenate([section(v0, np.cross(omega, A, axisb=0, axisc=0)), np.zeros(N_A)])
    axis = A[:, 1]
    swing = np.cross(omega, axis)
    expected = (
        0.5 * RHO_A * (LENGTH * v0 @ v0 + LENGTH**2 * v0 @ swing + LENGTH**3 / 3 * swing @ swing)
        + 0.5 * RHO_J * LENGTH * (omega @ axis) ** 2
    )
    np.testing.assert_allclose(0.5 * xd @ mass_matrix(modes, x) @ xd, expected, rtol=1e-12)
    np.testing.assert_allclose(kinetic_energy(modes, x, xd), expected, rtol=1e-12)


@CASES
@given(seed=SEEDS)
def test_distributed_load_is_the_gradient_of_its_potential(seed):
    """A constant f is conservative: Q_ext = ∂/∂x (f · ∫r(y) dy)."""
    rng = np.random.default_rng(seed)
    modes, shapes_at, _ = synthetic_substructure(rng)
    x, _ = random_state(rng)
    f = rng.normal(size=3)

    def work(z):
        r, A, a = z[0:3], z[3:12].reshape(3, 3).T, z[N_SECTION:]

        def point(s):
            return r + A @ (np.array([0.0, s * LENGTH, 0.0]) + shapes_at(s) @ a)

        return f @ gauss_integral(point, LENGTH, GAUSS_POINTS)

    expected = central_gradient(work, x)
    np.testing.assert_allclose(distributed_load(modes, x, f), expected, atol=1e-9)


def test_linear_element_mass_integrates_linear_fields_exactly():
    """1ᵀM1 = ρA l and yᵀMy = ρA l³/3 on a graded mesh."""
    node_y = graded_nodes()
    M = linear_element_mass(node_y, RHO_A)
    ones = np.ones_like(node_y)
    np.testing.assert_allclose(ones @ M @ ones, RHO_A * LENGTH, rtol=1e-14)
    np.testing.assert_allclose(node_y @ M @ node_y, RHO_A * LENGTH**3 / 3, rtol=1e-14)


def end_section_state(rng, local_rotation, eta):
    """y = [p₀, a, p₁]: random frame, end section at A₀(ȳ(l) + local end displacement)."""
    A0 = Rotation.random(random_state=rng).as_matrix()
    r0 = rng.normal(size=3)
    a = np.concatenate([eta, rng.normal(size=N_A - 6)])
    r1 = r0 + A0 @ np.array([eta[0], LENGTH + eta[2], eta[1]])
    return np.concatenate([section(r0, A0), a, section(r1, A0 @ local_rotation)])


@CASES
@given(seed=SEEDS, angle=moderate_floats(-1.2, 1.2))
def test_constraints_measure_sines_of_single_axis_end_rotations(seed, angle):
    """Rotation of the end section about the frame's w, u, v by α gives η₄ = −sin α (v tilts
    towards −u), η₅ = sin α (towards +w), η_t = sin α (docs/coordinates.md signs)."""
    rng = np.random.default_rng(seed)
    displacement = 0.1 * rng.normal(size=3)
    for axis, slot, sign in ((2, 3, -1.0), (0, 4, 1.0), (1, 5, 1.0)):
        rotation = Rotation.from_rotvec(angle * np.eye(3)[axis]).as_matrix()
        eta = np.concatenate([displacement, np.zeros(3)])
        eta[slot] = sign * np.sin(angle)
        phi = constraints(end_section_state(rng, rotation, eta), LENGTH, N_A)
        np.testing.assert_allclose(phi, 0.0, atol=1e-14)


@CASES
@given(seed=SEEDS)
def test_constraint_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    y = rng.normal(size=2 * N_SECTION + N_A)
    expected = central_jacobian(lambda z: constraints(z, LENGTH, N_A), y)
    np.testing.assert_allclose(constraint_jacobian(y, N_A), expected, atol=1e-10)


@CASES
@given(
    seed=SEEDS,
    offset=moderate_floats(-0.3, 0.3),
    radius=moderate_floats(0.05, 0.5),
)
def test_disk_mass_matrix_gives_rigid_body_energy(seed, offset, radius):
    """½ṗᵀMṗ = ½m|v_c|² + ½ωᵀI_cω, solid cylinder: I = m(3R² + h²)/12 across the axis,
    m R²/2 about it (standard tables, e.g. Meriam & Kraige, Dynamics, Appendix D)."""
    rng = np.random.default_rng(seed)
    disk = ContactorDisk(mass=3.0, radius=radius, thickness=0.01, offset=offset)
    A = Rotation.random(random_state=rng).as_matrix()
    rd, omega = rng.normal(size=3), rng.normal(size=3)
    pd = section(rd, np.cross(omega, A, axisb=0, axisc=0))
    centre_velocity = rd + np.cross(omega, offset * A[:, 1])
    across = disk.mass * (3 * radius**2 + disk.thickness**2) / 12
    inertia = A @ np.diag([across, disk.mass * radius**2 / 2, across]) @ A.T
    expected = 0.5 * disk.mass * centre_velocity @ centre_velocity + 0.5 * omega @ inertia @ omega
    np.testing.assert_allclose(0.5 * pd @ disk_mass_matrix(disk) @ pd, expected, rtol=1e-12)


@CASES
@given(seed=SEEDS)
def test_unit_step_jacobians_match_small_step_differences(seed):
    """The unit-step Jacobians assume M(x)a, Q_v and Q_ext polynomial of degree ≤ 2: a small
    step (1e-4) differs only by rounding if that holds."""
    rng = np.random.default_rng(seed)
    modes, _, _ = synthetic_substructure(rng)
    x, xd = random_state(rng)
    a, f = rng.normal(size=x.size), rng.normal(size=3)
    dQ_dx, dQ_dxd = quadratic_velocity_jacobians(modes, x, xd)
    pairs = (
        (mass_product_jacobian(modes, x, a), lambda z: mass_matrix(modes, z) @ a, x),
        (dQ_dx, lambda z: quadratic_velocity_forces(modes, z, xd), x),
        (dQ_dxd, lambda zd: quadratic_velocity_forces(modes, x, zd), xd),
        (distributed_load_jacobian(modes, x, f), lambda z: distributed_load(modes, z, f), x),
    )
    for exact, fun, z in pairs:
        small = central_jacobian(fun, z, h=1e-4)
        np.testing.assert_allclose(exact, small, atol=1e-7 * (1 + np.abs(small).max()))


@CASES
@given(seed=SEEDS)
def test_constraint_terms_and_hessian_match_differences(seed):
    """γ = d/dε [Φ_y(y + εẏ) ẏ] and H = ∂(λᵀΦ_y)/∂y, by small central steps."""
    rng = np.random.default_rng(seed)
    n_y = 2 * N_SECTION + N_A
    y, yd, lam = rng.normal(size=n_y), rng.normal(size=n_y), rng.normal(size=12)
    h = 1e-4
    gamma = (
        constraint_jacobian(y + h * yd, N_A) @ yd - constraint_jacobian(y - h * yd, N_A) @ yd
    ) / (2 * h)
    np.testing.assert_allclose(constraint_terms(y, yd, N_A), gamma, atol=1e-8)
    hessian = central_jacobian(lambda z: lam @ constraint_jacobian(z, N_A), y, h=h)
    H = constraint_hessian(n_y, lam, N_A)
    np.testing.assert_allclose(H, H.T, atol=1e-14)
    np.testing.assert_allclose(H, hessian, atol=1e-8)
