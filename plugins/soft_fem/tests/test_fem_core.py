"""Physics checks of the full-order FEM core."""

import numpy as np
import pytest
from coopt_soft_fem.fem import mesh as M
from coopt_soft_fem.fem.contact import ContactParams
from coopt_soft_fem.fem.elements import elastic_forces, element_data
from coopt_soft_fem.fem.model import FullModel
from coopt_soft_fem.fem.pressure import chamber_volume, pressure_forces, pressure_jacobian_blocks
from coopt_soft_fem.fem.scene import Part, Scene, SimParams
from scipy.spatial.transform import Rotation

from coopt_core.errors import ConfigError


@pytest.fixture(scope="module")
def leg():
    return M.pneunet_leg(M.LegGeometry(n_chambers=3))


def _elems(mesh):
    young = np.array([m.young for m in mesh.materials])[mesh.material]
    nu = np.array([m.poisson for m in mesh.materials])[mesh.material]
    return element_data(mesh.nodes[mesh.tets], young, nu)


def test_mesh_is_valid(leg):
    assert leg.volumes().min() > 0
    assert len(leg.chamber_faces) > 0
    # chamber surfaces are closed: every edge is shared by exactly two faces, once per direction
    e = np.concatenate([leg.chamber_faces[:, [0, 1]], leg.chamber_faces[:, [1, 2]], leg.chamber_faces[:, [2, 0]]])
    fwd = {tuple(x) for x in e}
    assert all((b, a) in fwd for a, b in fwd)
    assert chamber_volume(leg.nodes, leg.chamber_faces) > 0
    disk = M.disk()
    np.testing.assert_allclose(disk.nodes[disk.node_sets["slot0"]], leg.nodes[leg.node_sets["attach"]], atol=1e-12)


def test_rigid_motion_gives_no_elastic_force(leg):
    data = _elems(leg)
    rng = np.random.default_rng(0)
    scale = np.abs(data.stiffness).max() * 10.0
    for _ in range(3):
        r = Rotation.random(random_state=rng).as_matrix()
        x = leg.nodes @ r.T + rng.normal(size=3) * 50
        f, _ = elastic_forces(x[leg.tets], data)
        assert np.abs(f).max() < 1e-10 * scale
    # and forces of a deformed state rotate with it (objectivity)
    xd = leg.nodes + rng.normal(scale=0.2, size=leg.nodes.shape)
    f0, _ = elastic_forces(xd[leg.tets], data)
    r = Rotation.random(random_state=rng).as_matrix()
    f1, _ = elastic_forces((xd @ r.T + 3.0)[leg.tets], data)
    np.testing.assert_allclose(f1, f0 @ r.T, atol=1e-9 * np.abs(f0).max())


def test_pressure_force_is_volume_gradient(leg):
    rng = np.random.default_rng(1)
    x = leg.nodes + rng.normal(scale=0.3, size=leg.nodes.shape)
    p = 37.0
    f = pressure_forces(x, leg.chamber_faces, np.full(len(leg.chamber_faces), p))
    nodes = np.unique(leg.chamber_faces)
    eps = 1e-5
    fd = np.zeros((len(nodes), 3))
    for k, n in enumerate(nodes):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[n, d] += eps
            xm[n, d] -= eps
            fd[k, d] = p * (chamber_volume(xp, leg.chamber_faces) - chamber_volume(xm, leg.chamber_faces)) / (2 * eps)
    np.testing.assert_allclose(f[nodes], fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    assert np.allclose(np.delete(f, nodes, axis=0), 0.0)
    # the load Jacobian matches finite differences of the forces
    rows, cols, blocks = pressure_jacobian_blocks(x, leg.chamber_faces, np.full(len(leg.chamber_faces), p))
    jac = np.zeros((leg.num_nodes, 3, leg.num_nodes, 3))
    np.add.at(jac, (rows, slice(None), cols), blocks)
    n = nodes[3]
    xp, xm = x.copy(), x.copy()
    xp[n, 1] += eps
    xm[n, 1] -= eps
    col = (pressure_forces(xp, leg.chamber_faces, np.full(len(leg.chamber_faces), p))
           - pressure_forces(xm, leg.chamber_faces, np.full(len(leg.chamber_faces), p))) / (2 * eps)
    np.testing.assert_allclose(jac[:, :, n, 1], col, atol=1e-6 * np.abs(col).max())


def test_cantilever_matches_beam_theory():
    length, width, height, young, load = 80.0, 10.0, 10.0, 1000.0, 10.0
    expected = load * length**3 / (3 * young * width * height**3 / 12)
    errors = []
    for cells in [(16, 2, 2), (32, 4, 4)]:
        b = M.box((length, width, height), cells, M.Material(young, 0.0), 0.01, origin=(0, 0, 50))
        fixed = np.nonzero(b.nodes[:, 0] < 1e-9)[0]
        tip = np.nonzero(b.nodes[:, 0] > length - 1e-9)[0]
        model = FullModel(Scene([Part(b, fixed=fixed)], params=SimParams(gravity=(0, 0, 0))))
        model.gravity[:] = 0.0
        model.gravity[tip, 2] = -load / len(tip)
        assert model.solve_static(np.zeros(1)) < 1e-6
        deflection = -(model.x[tip, 2].mean() - 55.0)
        errors.append(abs(deflection - expected) / expected)
    # linear tetrahedra are too stiff in bending (locking) and converge from below
    assert errors[1] < errors[0]
    assert errors[1] < 0.2


def _block_on_slope(angle_deg: float, seconds: float = 0.6, solver: str = "schedule"):
    g = 9800.0
    th = np.radians(angle_deg)
    # flat, so it cannot tip over before it slides (tipping needs tan(angle) > 20 / 4)
    cube = M.box((20, 20, 4), (2, 2, 1), M.Material(5000.0, 0.3), 0.01)
    cube.node_sets["contact"] = np.nonzero(cube.nodes[:, 2] < 1e-9)[0]
    prm = SimParams(gravity=(g * np.sin(th), 0.0, -g * np.cos(th)), rayleigh_mass=0.0, rayleigh_stiffness=0.0,
                    contact=ContactParams(stiffness=5000.0, friction=1.2, slip_velocity=0.05, solver=solver))
    model = FullModel(Scene([Part(cube)], params=prm))
    for _ in range(10):  # settle
        model.step(np.zeros(1))
    x0, t0, v0 = model.x[:, 0].mean(), model.time, model.v[:, 0].mean()
    steps = int(round(seconds / prm.dt))
    for _ in range(steps):
        assert model.step(np.zeros(1))
    t = model.time - t0
    return model.x[:, 0].mean() - x0 - v0 * t, t, g * (np.sin(th) - 1.2 * np.cos(th))


@pytest.mark.parametrize("solver", ["schedule", "newton"])
@pytest.mark.parametrize("angle", [30.0, 45.0, 49.0])
def test_block_sticks_below_friction_angle(angle, solver):
    assert np.tan(np.radians(angle)) < 1.2
    slide, t, _ = _block_on_slope(angle, solver=solver)
    # Only the regularised law's creep: steady speed eps * s / sqrt(1 - s^2) with s = tan / mu.
    s = np.tan(np.radians(angle)) / 1.2
    creep = 0.05 * s / np.sqrt(1 - s * s)
    assert abs(slide) < 1.5 * creep * t + 0.02


@pytest.mark.parametrize("solver", ["schedule", "newton"])
@pytest.mark.parametrize("angle", [55.0, 65.0])
def test_block_slides_above_friction_angle(angle, solver):
    slide, t, accel = _block_on_slope(angle, solver=solver)
    assert accel > 0
    assert slide == pytest.approx(0.5 * accel * t**2, rel=0.05)


def _implicit_friction_residual(model: FullModel, p: np.ndarray) -> float:
    """One step of ``model``; how far it is from the linearised backward-Euler step with the regularised
    friction law at its own end-of-step slips, ``|A dv - b + h P^T F(u)|_1 / (h sum mu f_n)``."""
    from coopt_soft_fem.fem.contact import regularised_friction

    h, ctp = model.scene.params.dt, model.scene.params.contact
    v0 = model.v.copy()
    data, rhs, cs = model._linear_system(p, h)
    assert model.step(p) and np.any(cs.active)
    act = model.contact_nodes[cs.active]
    force, _ = regularised_friction(model.v[act, :2], cs.fn[cs.active], ctp)
    r = model._matrix(data) @ (model.v - v0).ravel() - rhs
    r[3 * act] += h * force[:, 0]
    r[3 * act + 1] += h * force[:, 1]
    return float(np.abs(r).sum() / (h * ctp.friction * cs.fn[cs.active].sum()))


def test_newton_friction_solves_the_implicit_law_the_schedule_approximates(leg):
    """With ``solver="newton"`` a step on the floor is the implicit step with the regularised Coulomb law
    at its end-of-step slips (to its 1e-6 tolerance); the one-shot schedule leaves a residual of a
    sizeable fraction of the Coulomb force on this pressurised leg (the reason the solver exists)."""
    residuals = {}
    for solver in ("schedule", "newton"):
        prm = SimParams(contact=ContactParams(solver=solver))
        model = FullModel(Scene([Part(leg.transformed(np.eye(3), (0, 0, 0.5)), regulator=0)], params=prm))
        for k in range(30):
            model.step(np.array([10.0 * k]))
        residuals[solver] = max(_implicit_friction_residual(model, np.array([300.0 + 20 * k])) for k in range(5))
    assert residuals["newton"] < 1e-5
    assert residuals["schedule"] > 1e-2


def test_newton_friction_matches_an_independent_solution():
    """:func:`~coopt_soft_fem.fem.contact.newton_friction` on a small dense coupled system (SPD matrix,
    three touching nodes with sliding, sticking and in-between free slips) gives the solution that the
    slow but monotone lagged-coefficient iteration converges to."""
    from coopt_soft_fem.fem.contact import newton_friction, regularised_friction

    rng = np.random.default_rng(3)
    n, h = 9, 0.01
    q = rng.normal(size=(n, n))
    a = q @ q.T + n * np.eye(n)
    b = rng.normal(size=n)
    rows = np.array([0, 1, 3, 4, 6, 7])  # (x, y) of three nodes
    v0 = np.array([[3.0, -1.0], [0.02, 0.01], [0.3, 0.2]])
    fn = np.array([20.0, 2000.0, 300.0])
    ctp = ContactParams()

    def solve(hess, f0):
        aa, rr = a.copy(), b.copy()
        for i in range(3):
            ix = rows[2 * i : 2 * i + 2]
            aa[np.ix_(ix, ix)] += h * hess[i]
            rr[ix] -= h * (f0[i] + hess[i] @ v0[i])
        dv = np.linalg.solve(aa, rr)
        return v0 + dv[rows].reshape(3, 2), dv

    coef = ctp.friction * fn / np.sqrt((v0**2).sum(1) + ctp.slip_velocity**2)
    dv, iterations, residual = newton_friction(solve, coef, fn, ctp)
    assert residual <= ctp.tolerance and 0 < iterations < ctp.max_newton
    for _ in range(5000):  # lagged viscous coefficients: monotone, linear convergence
        u = solve(coef[:, None, None] * np.eye(2), np.zeros((3, 2)))[0]
        coef = ctp.friction * fn / np.sqrt((u**2).sum(1) + ctp.slip_velocity**2)
    u_ref, dv_ref = solve(coef[:, None, None] * np.eye(2), np.zeros((3, 2)))
    force, _ = regularised_friction(u_ref, fn, ctp)
    assert np.abs(force - coef[:, None] * u_ref).max() < 1e-9 * fn.max()  # the reference converged
    assert np.allclose(dv, dv_ref, rtol=1e-5, atol=1e-6 * np.abs(dv_ref).max())
    u = v0 + dv[rows].reshape(3, 2)
    assert np.linalg.norm(u[0]) > 10 * ctp.slip_velocity > 100 * np.linalg.norm(u[1])  # slides / sticks


def test_free_fall_is_implicit_euler():
    cube = M.box((10, 10, 10), (1, 1, 1), M.Material(1000.0, 0.3), 0.01, origin=(0, 0, 100))
    model = FullModel(Scene([Part(cube)], params=SimParams(rayleigh_mass=0.0, rayleigh_stiffness=0.0)))
    for _ in range(10):
        model.step(np.zeros(1))
    # backward Euler: v_k = -g h k, x_k = x0 - g h^2 k(k+1)/2
    np.testing.assert_allclose(model.x[:, 2].mean() - 105.0, -9800 * 1e-4 * 55, rtol=1e-9)


def test_unstable_step_is_flagged_not_nan(leg):
    prm = SimParams(gravity=(0, 0, 0), max_speed=50.0)
    lifted = leg.transformed(np.eye(3), (0, 0, 50))
    model = FullModel(Scene([Part(lifted, regulator=0, fixed=leg.node_sets["root"])], params=prm))
    ok = True
    for _ in range(20):
        ok = model.step(np.array([5000.0]))
        if not ok:
            break
    assert not ok and model.unstable and "max_speed" in model.reason
    assert "retried in steps down to 0.000625 s" in model.reason
    assert np.all(np.isfinite(model.x))
    assert model.step(np.array([0.0])) is False  # stays stopped


def test_diverged_step_is_redone_as_two_exact_half_steps(leg):
    """A step that fails its plausibility checks is replaced by two steps of half the length: the
    same state as a model stepping at dt / 2 (here the full step is made to fail)."""
    scene = lambda dt: Scene([Part(leg, regulator=0)], params=SimParams(dt=dt))  # noqa: E731
    model, fine = FullModel(scene(0.01)), FullModel(scene(0.005))
    trial = model._trial
    model._trial = lambda p, h: (False, "forced") if h == 0.01 else trial(p, h)
    for _ in range(3):
        assert model.step(np.array([100.0]))
        for _ in range(2):
            assert fine.step(np.array([100.0]))
    np.testing.assert_allclose(model.x, fine.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.v, fine.v, rtol=0, atol=1e-9)
    assert model.time == pytest.approx(0.03)
    model._trial = lambda p, h: (False, "forced")  # never plausible: flagged, state kept
    x = model.x.copy()
    assert not model.step(np.array([100.0])) and model.reason == "forced (retried in steps down to 0.000625 s)"
    np.testing.assert_array_equal(model.x, x)


def test_inverted_elements_are_counted(leg):
    model = FullModel(Scene([Part(leg)]))
    assert model._inverted(model.x) == 0
    x = model.x.copy()
    tet = model.tets[0]
    x[tet[3]] = x[tet[:3]].mean(axis=0) - (x[tet[3]] - x[tet[:3]].mean(axis=0))  # through its opposite face
    assert model._inverted(x) >= 1


def test_pressure_bends_leg_toward_bottom(leg):
    lifted = leg.transformed(np.eye(3), (0, 0, 50))
    model = FullModel(Scene([Part(lifted, regulator=0, fixed=leg.node_sets["root"])],
                            params=SimParams(gravity=(0, 0, 0))))
    tip = leg.node_sets["tip"]
    z = []
    for p in (50.0, 100.0):
        model.solve_static(np.array([p]))
        z.append(model.x[tip, 2].mean() - lifted.nodes[tip, 2].mean())
    assert z[0] < 0 and z[1] < 1.5 * z[0]  # bends down, more with more pressure


def test_refined_leg_is_the_same_solid_on_a_finer_mesh(leg):
    """``refine=2`` splits every cell into 8: the same solid, chambers and attachment points, and
    (linear tetrahedra lock in bending) a softer leg, bending further under the same pressure."""
    fine = M.pneunet_leg(M.LegGeometry(n_chambers=3, refine=2))
    assert fine.num_tets == 8 * leg.num_tets and fine.volumes().min() > 0
    assert fine.volumes().sum() == pytest.approx(leg.volumes().sum(), rel=1e-12)
    assert chamber_volume(fine.nodes, fine.chamber_faces) == pytest.approx(
        chamber_volume(leg.nodes, leg.chamber_faces), rel=1e-12)
    assert fine.lumped_masses().sum() == pytest.approx(leg.lumped_masses().sum(), rel=1e-12)
    np.testing.assert_allclose(fine.nodes[fine.node_sets["attach"]], leg.nodes[leg.node_sets["attach"]], atol=1e-12)
    bend = []
    for mesh in (leg, fine):
        lifted = mesh.transformed(np.eye(3), (0, 0, 50))
        model = FullModel(Scene([Part(lifted, regulator=0, fixed=mesh.node_sets["root"])],
                                params=SimParams(gravity=(0, 0, 0))))
        assert model.solve_static(np.array([10.0])) < 1e-6
        tip = mesh.node_sets["tip"]
        bend.append(model.x[tip, 2].mean() - lifted.nodes[tip, 2].mean())
    assert 1.2 * bend[0] < bend[1] < bend[0] < 0  # measured: -0.098 and -0.107 mm
    with pytest.raises(ConfigError, match="'refine' must be an integer >= 1"):
        M.LegGeometry(refine=0)
    with pytest.raises(ConfigError, match="'refine' must be an integer >= 1"):
        M.LegGeometry(refine=1.5)


def test_step_matrix_is_symmetric_and_its_factorization_solves_it(leg, monkeypatch):
    """The symmetric-mode LU (:func:`~coopt_soft_fem.fem.model.factorize`) relies on the step matrix being
    symmetric (pressure forces are a volume gradient, friction and contact add to the diagonal); it must
    solve it as accurately as SuperLU's default ordering, on a step with pressure, gravity and floor contact."""
    from coopt_soft_fem.fem import model as fem_model
    from scipy.sparse.linalg import splu

    matrices = []
    real = fem_model.factorize
    monkeypatch.setattr(fem_model, "factorize", lambda a: (matrices.append(a.copy()), real(a))[1])
    model = FullModel(Scene([Part(leg.transformed(np.eye(3), (0, 0, 0.5)), regulator=0)], params=SimParams()))
    for _ in range(3):
        assert model.step(np.array([150.0]))
    assert matrices and np.any(model.x[:, 2] < 0.0)  # it reached the floor
    a = matrices[-1].tocsc()
    assert abs(a - a.T).max() <= 1e-12 * abs(a).max()
    rhs = np.random.default_rng(0).normal(size=a.shape[0])
    x = real(a).solve(rhs)
    assert np.abs(a @ x - rhs).max() <= 1e-9 * np.abs(rhs).max()
    assert np.allclose(x, splu(a).solve(rhs), rtol=1e-8, atol=1e-12 * np.abs(x).max())
