"""The ANCF element: objectivity of the strain measures, exact derivatives, exact inertia."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from reference.model import build_beam
from settether.scenario import load_scenario, with_overrides

DETERMINISTIC = settings(derandomize=True, max_examples=8, deadline=None)


def _beam(elements: int = 4, *overrides: str):
    scenario = with_overrides(
        load_scenario("quick"),
        ['model="ancf"', 'damping.law="kelvin-voigt"', f"ancf.elements={elements}", *overrides],
    )
    return build_beam(scenario)


def _rigid(q: np.ndarray, R: np.ndarray, c: np.ndarray, n_nodes: int) -> np.ndarray:
    """Rotate every 3-vector of q by R and translate the node positions by c."""
    out = (q.reshape(-1, 3) @ R.T).ravel()
    for node in range(n_nodes):
        out[12 * node : 12 * node + 3] += c
    return out


rotations = st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3).map(
    lambda a: Rotation.from_euler("xyz", a).as_matrix()
)
shifts = st.lists(st.floats(-50.0, 50.0), min_size=3, max_size=3).map(np.array)


@DETERMINISTIC
@given(R=rotations, c=shifts, plane=st.sampled_from(["u", "w"]))
def test_rigid_motion_of_the_stress_free_arc_has_no_elastic_force(R, c, plane):
    beam, q0 = _beam(4, f'deviation.plane="{plane}"')
    st0 = beam.element.state(_rigid(q0, R, c, beam.n_el + 1))
    assert abs(st0.U) < 1e-18
    # force scale: EA·(element length) ≈ 4e6 N; the measures are exact to roundoff
    assert np.max(np.abs(st0.Qe)) < 1e-7


@DETERMINISTIC
@given(R=rotations, c=shifts, seed=st.integers(0, 2**16))
def test_energy_and_force_are_objective_in_a_deformed_state(R, c, seed):
    beam, q0 = _beam(3)
    q = q0 + 1e-3 * np.random.default_rng(seed).standard_normal(beam.n_q)
    st_q = beam.element.state(q)
    st_r = beam.element.state(_rigid(q, R, c, beam.n_el + 1))
    assert np.isclose(st_r.U, st_q.U, rtol=1e-9)
    rotated = (st_q.Qe.reshape(-1, 3) @ R.T).ravel()
    assert np.allclose(st_r.Qe, rotated, rtol=1e-7, atol=1e-9 * np.max(np.abs(st_q.Qe)))


def _central(f, x: np.ndarray, eps: float) -> np.ndarray:
    cols = []
    for i in range(len(x)):
        d = np.zeros_like(x)
        d[i] = eps
        cols.append((f(x + d) - f(x - d)) / (2 * eps))
    return np.array(cols).T


def test_force_and_tangent_are_the_derivatives_of_the_energy():
    beam, q0 = _beam(2)
    el = beam.element
    rng = np.random.default_rng(1)
    q = q0 + 1e-3 * rng.standard_normal(beam.n_q)
    qd = rng.standard_normal(beam.n_q)
    st_q = el.state(q)
    grad = _central(lambda x: np.array([el.state(x).U]), q, 1e-6)[0]
    assert np.allclose(-grad, st_q.Qe, rtol=1e-5, atol=1e-6 * np.max(np.abs(st_q.Qe)))
    K = el.matrix(el.stiffness(st_q)).toarray()
    K_fd = -_central(lambda x: el.state(x).Qe, q, 1e-7)
    assert np.allclose(K, K_fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(K)))
    beta = 0.3
    Qd, Kd, Cd = el.damping(st_q, qd, beta)
    Cd_fd = -_central(lambda v: el.damping(st_q, v, beta)[0], qd, 1e-4)
    Kd_fd = -_central(lambda x: el.damping(el.state(x), qd, beta)[0], q, 1e-7)
    assert np.allclose(el.matrix(Cd).toarray(), Cd_fd, atol=1e-6 * np.max(np.abs(Cd)))
    assert np.allclose(el.matrix(Kd).toarray(), Kd_fd, atol=1e-5 * np.max(np.abs(Kd)))
    # Kelvin–Voigt dissipates: −Q_d·q̇ = β Σ W ṡ² ≥ 0, and C_d = β K_material
    assert -Qd @ qd > 0.0
    K_material = el.matrix(el.stiffness(st_q, geometric=False)).toarray()
    assert np.allclose(el.matrix(Cd).toarray(), beta * K_material)


def test_mass_matrix_gives_the_exact_rigid_body_kinetic_energies():
    beam, q0 = _beam(5, 'deviation.kind="none"')
    scenario = load_scenario("quick")
    mat, disk, L = scenario.tether.material, scenario.contactor, scenario.tether.length
    v = np.array([0.3, -1.1, 0.7])
    translation = np.zeros(beam.n_q)
    for node in range(beam.n_el + 1):
        translation[beam.slot(node, "r")] = v
    total_mass = mat.mass_per_length * L + disk.mass
    assert np.isclose(beam.kinetic_energy(translation), 0.5 * total_mass * (v @ v), rtol=1e-13)
    # spin ω about the tether axis Y: ḋ = ω × d for the directors, r and r' at rest
    omega = np.array([0.0, 2.0, 0.0])
    spin = np.zeros(beam.n_q)
    for node in range(beam.n_el + 1):
        for name in ("d_u", "d_w"):
            spin[beam.slot(node, name)] = np.cross(omega, q0[beam.slot(node, name)])
    polar = mat.rotary_inertia_per_length * L + disk.polar_inertia
    assert np.isclose(beam.kinetic_energy(spin), 0.5 * polar * 4.0, rtol=1e-13)


def test_the_drive_rotates_the_root_section_about_y_as_documented():
    # docs/coordinates.md: u_0 = [cos θ, 0, −sin θ], w_0 = [sin θ, 0, cos θ]
    beam, _ = _beam(2, 'spin.profile="linear"')
    spin = with_overrides(load_scenario("quick"), ['spin.profile="linear"']).spin
    for t in (0.0, 3.0, 12.0):
        g, gd, gdd = beam.drive.values(t)
        th = spin.angle(t)
        assert np.allclose(g, [0, 0, 0, np.cos(th), 0, -np.sin(th), np.sin(th), 0, np.cos(th)])
        eps = 1e-5
        assert np.allclose(
            gd,
            (beam.drive.values(t + eps)[0] - beam.drive.values(t - eps)[0]) / (2 * eps),
            atol=1e-8,
        )
        assert np.allclose(
            gdd,
            (beam.drive.values(t + eps)[1] - beam.drive.values(t - eps)[1]) / (2 * eps),
            atol=1e-7,
        )
