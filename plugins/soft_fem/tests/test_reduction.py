"""Model-order reduction: POD, NNLS, ECSW, modular rotation, caching (tiny meshes only).

One file for the reduction pipeline end to end (about 500 lines): its tests share the tiny meshes and
their cached reductions.
"""

import numpy as np
import pytest
import scipy.optimize as so
from coopt_soft_fem.fem import mesh as M
from coopt_soft_fem.fem.contact import ContactParams
from coopt_soft_fem.fem.model import FullModel
from coopt_soft_fem.fem.reduced import ReducedModel
from coopt_soft_fem.fem.robot import crawler_meshes, crawler_scene, slot_rotation
from coopt_soft_fem.fem.scene import SimParams
from coopt_soft_fem.reduction import build as B
from coopt_soft_fem.reduction.nnls import nnls_tol
from coopt_soft_fem.reduction.part import PartReduction
from coopt_soft_fem.reduction.pod import orthonormal_basis, pod_basis, rigid_planar_modes
from coopt_soft_fem.reduction.presets import PartRecipe, ReductionPreset, get_preset
from coopt_soft_fem.reduction.snapshots import (
    TEST_ANIMATION_DESIGNS,
    animate,
    gray_code,
    hypercube_schedule,
    layout_class,
    random_gait_runs,
)

from coopt_core.errors import ConfigError

TINY = M.LegGeometry(n_chambers=1, chamber_length=10.0)


def test_nnls_matches_scipy_and_stops_at_tolerance():
    rng = np.random.default_rng(0)
    g = rng.normal(size=(50, 30))
    b = rng.normal(size=50)
    w, r = nnls_tol(g, b)
    w2, r2 = so.nnls(g, b)
    np.testing.assert_allclose(w, w2, atol=1e-10)
    g = np.abs(rng.normal(size=(200, 300)))
    b = g @ np.ones(300)
    counts = []
    for tol in (0.1, 0.01, 0.001):
        w, r = nnls_tol(g, b, tol)
        assert r <= tol and np.all(w >= 0)
        assert np.linalg.norm(g @ w - b) / np.linalg.norm(b) == pytest.approx(r, rel=1e-6)
        counts.append(int((w > 0).sum()))
    assert counts[0] < counts[1] < counts[2] < 300


def test_pod_tolerance_and_rigid_modes():
    rng = np.random.default_rng(1)
    n = 40
    modes = np.linalg.qr(rng.normal(size=(3 * n, 5)))[0]
    amps = rng.normal(size=(100, 5)) * np.array([10, 5, 1, 0.1, 0.01])
    snaps = (amps @ modes.T).reshape(100, n, 3)
    for tol, expect in ((0.1, 2), (0.01, 3), (1e-3, 4), (0.0, 5)):
        basis, sv = pod_basis(snaps, tol)
        k = basis.shape[2]
        assert np.sqrt(max(0.0, 1.0 - (sv[:k] ** 2).sum() / (sv**2).sum())) <= tol + 1e-7
        assert k == expect
    rest = rng.normal(size=(n, 3)) * 30
    basis = orthonormal_basis([rigid_planar_modes(rest), basis])
    flat = basis.reshape(3 * n, -1)
    np.testing.assert_allclose(flat.T @ flat, np.eye(flat.shape[1]), atol=1e-12)
    # any yaw of the whole part, by any angle, is inside the span
    for angle in (0.3, 2.0, -3.0):
        d = (rest @ slot_rotation(0).T @ M.np.array([[np.cos(angle), -np.sin(angle), 0],
                                                       [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]).T) - rest
        d = d + np.array([3.0, -2.0, 1.0])
        resid = d.ravel() - flat @ (flat.T @ d.ravel())
        assert np.abs(resid).max() < 1e-9 * np.abs(d).max()


def test_gray_code_is_hamiltonian_path():
    verts = gray_code(4)
    assert len({tuple(v) for v in verts}) == 16
    assert all(np.abs(a - b).sum() == 1 for a, b in zip(verts, verts[1:]))


def _identity_scene(design, params, tie="nodes"):
    leg, dsk = crawler_meshes(TINY)
    return crawler_scene(design, TINY, params, PartReduction.identity(leg), PartReduction.identity(dsk), tie=tie)


@pytest.mark.parametrize("tie", ["nodes", "root"])
def test_all_modes_all_elements_reproduce_full_model(tie):
    design = (1, 0, 0, 2, 0, 0, 0, 0)
    # Off the floor (no contact switching): agreement to round-off, with pressure, ties and damping.
    prm = SimParams(contact=ContactParams(floor_z=-1000.0))
    full = FullModel(crawler_scene(design, TINY, prm, tie=tie))
    red = ReducedModel(_identity_scene(design, prm, tie))
    for k in range(12):
        p = np.array([300.0 * min(1.0, k / 6), 100.0, 0.0])
        assert full.step(p) and red.step(p)
    scale = np.abs(full.positions() - full.rest).max()
    assert scale > 1.0
    assert np.abs(full.positions() - red.positions()).max() < 1e-8 * scale
    # Landing on the floor and pressurized there, with normal damping and friction: equal to
    # round-off at every step (the reduced step once counted the normal contact damping twice and
    # was 0.2 mm off here).
    # The same with friction solved by Newton's method (anisotropic friction tangents in both models).
    for solver in ("schedule", "newton"):
        prm = SimParams(contact=ContactParams(solver=solver))
        full = FullModel(crawler_scene(design, TINY, prm, tie=tie))
        red = ReducedModel(_identity_scene(design, prm, tie))
        for k in range(25):
            p = np.array([300.0 * min(1.0, k / 10), 0.0, 0.0])
            assert full.step(p) and red.step(p)
            assert np.abs(full.positions() - red.positions()).max() < 1e-8 * scale
        assert np.count_nonzero(full.positions()[full.contact_nodes, 2] < prm.contact.floor_z) > 10


def test_single_precision_rows_track_double_precision(tiny_snapshots):
    """Single-precision element rows (the default for reduced bases) follow the double-precision
    step of a POD reduction: closely in free fall (pressure, ties, damping, a large translation), up
    to contact active-set round-off on the floor. A full basis stays double by default; an unknown
    precision is a ConfigError naming the valid ones."""
    leg, dsk = crawler_meshes(TINY)
    red = B.reduce_part(leg, tiny_snapshots["leg"], 1e-3, 0.01)
    red_disk = B.reduce_part(dsk, tiny_snapshots["disk"], 1e-3, 0.01)
    design = (1, 0, 0, 2, 0, 0, 0, 0)
    for floor_z, tol in ((-1000.0, 1e-7), (0.0, 1e-4)):
        prm = [SimParams(contact=ContactParams(floor_z=floor_z), row_precision=rp) for rp in ("auto", "double")]
        models = [ReducedModel(crawler_scene(design, TINY, pr, red, red_disk)) for pr in prm]
        assert models[0].groups[1].dtype == np.float32 and models[1].groups[1].dtype == np.float64
        rest = models[1].positions()
        for k in range(40):
            p = np.array([300.0 * min(1.0, k / 10), 100.0, 0.0])
            assert all(m.step(p) for m in models)
        scale = np.abs(models[1].positions() - rest).max()
        assert scale > 1.0
        assert np.abs(models[0].positions() - models[1].positions()).max() < tol * scale
    assert ReducedModel(_identity_scene(design, SimParams())).groups[1].dtype == np.float64
    with pytest.raises(ConfigError, match="row_precision 'half'.*auto, single, double"):
        ReducedModel(_identity_scene(design, SimParams(row_precision="half")))


def test_root_ties_embed_the_leg_root_in_the_disk_and_resist_only_deformation():
    leg, dsk = crawler_meshes(TINY)
    sc = crawler_scene((0, 0, 1, 0, 0, 0, 0, 0), TINY, SimParams(contact=ContactParams(floor_z=-1000.0)), tie="root")
    ties = sc.ties()
    assert len(ties) == len(leg.node_sets["root_block"]) > len(leg.node_sets["attach"])
    rest = [p.rest_world() for p in sc.parts]
    for t in ties:  # each tied leg node sits at its disk point, with weights summing to 1
        point = np.asarray(t.weights_b) @ rest[0][list(t.nodes_b)]
        np.testing.assert_allclose(point, rest[1][t.node_a], atol=1e-9)
        assert sum(t.weights_b) == pytest.approx(1.0)
    model = FullModel(sc)
    zero_p = np.zeros(sc.n_regulators)
    # a rigid motion of the whole robot stretches no tie: same forces as at rest (gravity), rotated
    rot = slot_rotation(1) @ np.array([[1.0, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    moved = model.rest @ rot.T + np.array([3.0, -2.0, 5.0])
    tie_f = lambda x: -sc.params.attach_stiffness * (model.tie_j.T @ (model.tie_j @ x - model.tie_d0))  # noqa: E731
    assert np.abs(tie_f(moved)).max() < 1e-6 * sc.params.attach_stiffness
    # pulling the disk sideways loads the leg's root block, not only four nodes
    shifted = model.rest.copy()
    shifted[: dsk.num_nodes, 0] += 0.01
    f_leg = tie_f(shifted)[dsk.num_nodes:]
    assert (np.abs(f_leg[:, 0]) > 1e-9).sum() == len(ties)
    assert model.forces(model.rest, np.zeros_like(model.rest), zero_p).shape == model.rest.shape
    with pytest.raises(ValueError, match="valid: nodes, root"):
        crawler_scene((1, 0, 0, 0, 0, 0, 0, 0), TINY, tie="glue")


@pytest.fixture(scope="module")
def tiny_snapshots():
    targets, duration = hypercube_schedule(2, 0.1, 300.0, 600.0)
    out = animate((1, 0, 0, 0, 2, 0, 0, 0), 2, targets, duration, TINY, rate=600.0, every=1)
    assert not out["unstable"]
    return out


def test_basis_rotation_is_exact_for_a_rotated_mesh(tiny_snapshots):
    leg, _ = crawler_meshes(TINY)
    red = B.reduce_part(leg, tiny_snapshots["leg"], 1e-4, 0.01)
    for slot in (1, 3, 6):
        rot = slot_rotation(slot)
        rotated_mesh = leg.transformed(rot)
        # snapshots of the same motions seen in the rotated mesh's frame
        snaps_rot = tiny_snapshots["leg"] @ rot.T
        direct = B.reduce_part(rotated_mesh, snaps_rot, 1e-4, 0.01)
        assert direct.num_modes == red.num_modes
        a = red.rotated(rot).reshape(-1, red.num_modes)
        b = direct.basis.reshape(-1, direct.num_modes)
        # same subspace: projecting one onto the other loses nothing
        assert np.abs(b - a @ (a.T @ b)).max() < 1e-8
        np.testing.assert_array_equal(np.sort(direct.elements), np.sort(red.elements))


def test_rotated_slot_motion_is_rotated_motion(tiny_snapshots):
    """A leg reduced once moves identically in every slot, up to the slot rotation (on the floor)."""
    from coopt_soft_fem.fem.scene import Part, Scene

    leg, _ = crawler_meshes(TINY)
    red_leg = B.reduce_part(leg, tiny_snapshots["leg"], 1e-4, 0.01)
    runs = {}
    for slot in (0, 3):
        part = Part(leg, rotation=slot_rotation(slot), regulator=0, reduction=red_leg)
        model = ReducedModel(Scene([part], n_regulators=1))
        for k in range(25):
            assert model.step(np.array([300.0 * min(1, k / 8)]))
        runs[slot] = model.positions()
    assert np.abs(runs[0] - leg.nodes).max() > 0.5
    np.testing.assert_allclose(runs[3], runs[0] @ slot_rotation(3).T, atol=1e-7)


def test_reduced_model_tracks_full_model(tiny_snapshots):
    leg, dsk = crawler_meshes(TINY)
    red_leg = B.reduce_part(leg, tiny_snapshots["leg"], 1e-6, 1e-4)
    red_disk = B.reduce_part(dsk, tiny_snapshots["disk"], 1e-6, 1e-4)
    assert red_leg.info["elements"] < leg.num_tets
    design = (1, 0, 0, 0, 2, 0, 0, 0)
    targets, duration = hypercube_schedule(2, 0.1, 300.0, 600.0)
    full = animate(design, 2, targets, duration, TINY, rate=600.0, every=1)
    red = animate(design, 2, targets, duration, TINY, rate=600.0, every=1, model_cls=ReducedModel,
                  leg_reduction=red_leg, disk_reduction=red_disk)
    motion = np.abs(full["positions"] - full["positions"][:1]).max()
    err = np.linalg.norm(full["positions"] - red["positions"], axis=2).mean()
    assert err < 0.05 * motion  # training animation, so close; benchmarks test generalisation


def test_reduction_file_roundtrip_and_cache_errors(tmp_path, monkeypatch, tiny_snapshots):
    leg, dsk = crawler_meshes(TINY)
    red = B.reduce_part(leg, tiny_snapshots["leg"], 1e-3, 0.01)
    red.save(tmp_path / "r.npz")
    back = PartReduction.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.basis, red.basis)
    np.testing.assert_array_equal(back.elements, red.elements)
    assert back.info["modes"] == red.info["modes"]
    with pytest.raises(ConfigError, match="cannot be used with mesh"):
        back.check_mesh(dsk)
    monkeypatch.setattr(B, "PACKAGED", tmp_path / "none")
    monkeypatch.setenv("COOPT_SOFT_FEM_CACHE", str(tmp_path / "cache"))
    with pytest.raises(ConfigError, match="build_reductions"):
        B.load_reductions(TINY, 0.5, 0.5)
    (tmp_path / "bad.npz").write_text("not a zip")
    with pytest.raises(ConfigError, match="Cannot read"):
        PartReduction.load(tmp_path / "bad.npz")


def test_presets_build_and_load_by_name(tmp_path, monkeypatch, tiny_snapshots):
    monkeypatch.setattr(B, "PACKAGED", tmp_path / "none")
    monkeypatch.setenv("COOPT_SOFT_FEM_CACHE", str(tmp_path / "cache"))
    preset = ReductionPreset("tiny", "a test recipe", leg=PartRecipe(1e-3, 0.01, 60), disk=PartRecipe(1e-3, 0.5, 0))
    leg, dsk = B.build_preset(preset, TINY, 300.0, snapshots=tiny_snapshots, log=lambda *a: None)
    leg_mesh, disk_mesh = crawler_meshes(TINY)
    assert 0 < len(leg.elements) < leg_mesh.num_tets and leg.info["ecsw_states"] == 60
    # ecsw_states=0: every element at weight 1, whatever the ECSW tolerance
    np.testing.assert_array_equal(dsk.elements, np.arange(disk_mesh.num_tets))
    np.testing.assert_array_equal(dsk.weights, 1.0)
    back_leg, back_disk = B.load_reductions(TINY, p_max=300.0, preset=preset)
    np.testing.assert_array_equal(back_leg.basis, leg.basis)
    assert back_disk.info["preset"] == "tiny"
    assert B.reduction_key(TINY, 0.0, 0.0, 300.0, preset) != B.reduction_key(TINY, 1e-3, 0.01, 300.0)
    # the top pressure as an int or a float (240 or 240.0, or a map's 239.99999999) is the same key
    assert B.reduction_key(TINY, 1e-3, 0.01, 300) == B.reduction_key(TINY, 1e-3, 0.01, 300.0) \
        == B.reduction_key(TINY, 1e-3, 0.01, 299.99999999)
    with pytest.raises(ConfigError, match="build_reductions --preset accurate"):
        B.load_reductions(TINY, preset=get_preset("accurate"))
    with pytest.raises(ConfigError, match="'acurate' is not a reduction preset. Did you mean 'accurate'"):
        get_preset("acurate")


def test_build_command_rejects_an_unknown_preset(capsys):
    from coopt_soft_fem.build_reductions import main

    assert main(["--preset", "acurate"]) == 2
    err = capsys.readouterr().err
    assert "--preset 'acurate' is not a reduction preset. Did you mean 'accurate'?" in err and "Traceback" not in err
    assert main(["--refine", "0"]) == 2
    assert "'refine' must be an integer >= 1" in capsys.readouterr().err
    assert main(["--refine", "2"]) == 2  # at the default map's top, which the refined leg does not hold
    assert "--p-max 343.5 puts the top pressure at 343.5 sim kPa" in capsys.readouterr().err
    assert main(["--p-max", "-5"]) == 2
    assert "--p-max must be a positive simulated pressure (kPa); got -5.0" in capsys.readouterr().err


def test_snapshot_recipe_scales_with_the_pressure_top():
    """At the default top (343.5 sim kPa) the snapshot rates and file names are the shipped recipe's;
    another top scales both rates and gets its own snapshot files (they were once shared)."""
    from coopt_soft_fem.env import PressureMap

    assert B.snapshot_rates(343.5) == (600.0, 150.0 * PressureMap().slope)
    hyper, gait = B.snapshot_rates(240.0)
    assert np.isclose(hyper, 600.0 * 240 / 343.5) and np.isclose(gait, 150.0 * PressureMap().slope * 240 / 343.5)
    assert B.snapshot_tag(M.LegGeometry(), 343.5) == ""
    assert B.snapshot_tag(M.LegGeometry(refine=2), 343.5) == "_r2"
    assert B.snapshot_tag(M.LegGeometry(refine=2), 240.0) == "_r2_p240"


def test_shipped_accurate_preset_loads():
    """The accurate preset's reduction (139 leg modes, 614 elements) ships with the package."""
    leg, dsk = B.load_reductions(M.LegGeometry(), preset=get_preset("accurate"))
    assert (leg.num_modes, len(leg.elements)) == (139, 614)
    assert len(dsk.elements) == crawler_meshes(M.LegGeometry())[1].num_tets


@pytest.mark.parametrize("hyper_tol, sizes, solver", [(1e-3, (162, 613, 55, 221), "schedule"),
                                                       (5e-4, (162, 869, 55, 233), "newton")])
def test_refined_reduction_loads_and_steps(hyper_tol, sizes, solver):
    """The thesis-size mesh's reductions (built on demand into the cache, not shipped) for the map scaled
    to 240 sim kPa run a two-leg robot: ECSW 1e-3 (162 leg modes, 613 elements; 55 disk modes) and ECSW
    5e-4 (869 elements; docs/soft_fem_results.md). Skipped where the cache does not hold them."""
    geom = M.LegGeometry(refine=2)
    try:
        leg, dsk = B.load_reductions(geom, 1e-4, hyper_tol, 240.0)
    except ConfigError:
        pytest.skip(f"the refined reduction is not in the cache {B.cache_dir()}; build it with 'python -m "
                    f"coopt_soft_fem.build_reductions --mode-tol 0.0001 --hyper-tol {hyper_tol:g} --refine 2 "
                    "--p-max 240' (about an hour of CPU)")
    assert (leg.num_modes, len(leg.elements), dsk.num_modes, len(dsk.elements)) == sizes
    res = animate((1, 0, 2, 0, 0, 0, 0, 0), 3, lambda t: np.array([240.0, 0.0, 0.0]), 0.2, geom,
                  SimParams(contact=ContactParams(solver=solver)), rate=411.0, every=5, model_cls=ReducedModel,
                  leg_reduction=leg, disk_reduction=dsk)
    assert not res["unstable"] and np.isfinite(res["positions"]).all()
    bend = np.abs(res["positions"][-1] - res["positions"][0]).max()
    assert 1.0 < bend < 100.0, bend  # the inflated leg bends by millimetres, not by nothing or by metres


def test_shipped_reductions_track_full_order():
    """Both shipped reductions against the full model on 0.6 s of two legs on the floor (settling, then
    one leg inflating, then the other): the accurate preset within 4% (measured 1.6%), several times
    closer than the default (22% here: its error is largest while the robot settles). Stale shipped
    files, or physics changed under them, fail this."""
    hi = 343.5

    def targets(t):
        return np.array([hi, 0.0, 0.0]) if t < 0.3 else np.array([0.0, hi, 0.0])

    geom, design = M.LegGeometry(), (1, 0, 2, 0, 0, 0, 0, 0)
    full = animate(design, 3, targets, 0.6, geom, rate=588.75, every=5)
    motion = np.sqrt(np.mean(np.sum((full["positions"] - full["positions"][:1]) ** 2, axis=2)))
    errors = {}
    for name in ("default", "accurate"):
        leg, dsk = B.load_reductions(geom, preset=None if name == "default" else get_preset(name))
        red = animate(design, 3, targets, 0.6, geom, rate=588.75, every=5, model_cls=ReducedModel,
                      leg_reduction=leg, disk_reduction=dsk)
        errors[name] = np.sqrt(np.mean(np.sum((full["positions"] - red["positions"]) ** 2, axis=2))) / motion
    assert errors["accurate"] < 0.04 and errors["accurate"] < errors["default"] / 4, errors


def test_random_gait_runs_avoid_the_test_layouts():
    runs = random_gait_runs(10, 300.0)
    designs = [d for d, _, _ in runs]
    assert designs == [d for d, _, _ in random_gait_runs(10, 300.0)]  # seeded
    classes = {layout_class(d) for d in designs}
    assert len(classes) == 10 and not classes & {layout_class(d) for d in TEST_ANIMATION_DESIGNS.values()}
    assert layout_class((1, 0, 2, 0, 0, 0, 0, 0)) == layout_class((0, 0, 0, 0, 0, 1, 0, 1))  # rotated + mirrored
    for design, n, targets in runs:
        assert 3 <= n <= 6 and sorted(r for r in design if r) == list(range(1, n + 1))  # one regulator per leg
        p = np.array([targets(t) for t in np.linspace(0, 6, 61)])
        assert p.shape == (61, n) and p.min() >= 0 and p.max() <= 300.0 and p.max() > 250.0


@pytest.mark.parametrize("edges", [False, True], ids=["precomputed-rows", "rows-from-edges"])
@pytest.mark.parametrize("design", [(1, 0, 0, 2, 0, 0, 0, 0), (1, 0, 2, 0, 1, 0, 2, 0)])
def test_reduced_kernels_match_element_projection(tiny_snapshots, design, edges, monkeypatch):
    """Frame-linear element rows (precomputed, or from edge differences as for large reductions)
    and quadratic pressure terms (the upper triangles of the symmetric tensor): forces equal the
    weighted projection of the element forces, the tangent matches finite differences (2 and 4
    legs, double-precision rows)."""
    from coopt_soft_fem.fem import reduced as R
    from coopt_soft_fem.fem.elements import elastic_forces
    from coopt_soft_fem.fem.pressure import pressure_forces
    from coopt_soft_fem.reduction.ecsw import mesh_elements

    if edges:
        monkeypatch.setattr(R, "EDGE_ROWS_MIN_BYTES", 0)
    leg, dsk = crawler_meshes(TINY)
    red = B.reduce_part(leg, tiny_snapshots["leg"], 1e-4, 0.01)
    model = ReducedModel(crawler_scene(design, TINY, SimParams(row_precision="double"), red,
                                       PartReduction.identity(dsk)))
    grp = model.groups[1]
    assert (grp.E is not None) == edges and (grp.P is None) == edges
    rng = np.random.default_rng(3)
    q = rng.normal(size=(grp.G, grp.m)) * 2.0
    p = np.array([250.0, 80.0, 120.0, 40.0])[: grp.G]
    f, kel, kp = grp.internal(q, p, refresh=True)
    basis = red.basis
    data = mesh_elements(leg).subset(red.elements)
    tets = leg.tets[red.elements]
    for g in range(grp.G):
        x = leg.nodes + (basis.reshape(-1, grp.m) @ q[g]).reshape(-1, 3)
        fe, _ = elastic_forces(x[tets], data)
        want = np.einsum("eaim,eai,e->m", basis[tets], fe, red.weights)
        want += p[g] * np.einsum("nim,ni->m", basis, pressure_forces(x, leg.chamber_faces,
                                                                         np.ones(len(leg.chamber_faces))))
        assert np.abs(f[g] - want).max() < 1e-9 * np.abs(want).max()
    # elastic tangent = weighted projection of the element tangents R K R^T at the same state
    from coopt_soft_fem.fem.elements import rotations, tangent_blocks

    x = leg.nodes + (basis.reshape(-1, grp.m) @ q[1]).reshape(-1, 3)
    kt = tangent_blocks(rotations(x[tets], data), data)
    pe = basis[tets].reshape(len(tets), 12, -1)
    want = np.einsum("eim,eij,ejn,e->mn", pe, kt, pe, red.weights)
    assert np.abs(kel[1] - want).max() < 1e-9 * np.abs(want).max()
    # pressure tangent: exact (the chamber volume is cubic), so it matches central differences
    d = rng.normal(size=grp.m) * 1e-3

    def fp(qg):
        qq = q.copy()
        qq[0] = qg
        return grp.internal(qq, p, refresh=False)[0][0] - grp.internal(qq, 0 * p, refresh=False)[0][0]

    fd = -(fp(q[0] + d) - fp(q[0] - d)) / 2
    assert np.abs(fd - kp[0] @ d).max() < 1e-6 * np.abs(kp[0] @ d).max()


def test_implicit_slip_speed_solves_the_regularised_law():
    from coopt_soft_fem.fem.contact import implicit_slip_speed

    prm = ContactParams()
    rng = np.random.default_rng(0)
    free = 10 ** rng.uniform(-4, 3, 2000)
    k = 10 ** rng.uniform(-4, 3, 2000) * (rng.random(2000) > 0.1)
    u = implicit_slip_speed(free, np.ones_like(free), k / prm.friction, prm)
    eps = prm.slip_velocity
    resid = u + k * u / np.sqrt(u * u + eps * eps) - free
    assert np.all(u >= 0) and np.all(u <= free)
    assert np.abs(resid).max() < 1e-10 * (free.max() + eps)
    assert np.all(np.abs(resid) <= 1e-11 * (free + eps))


def test_missing_reduction_names_the_command_that_builds_it(tmp_path, monkeypatch):
    """A refined mesh has no shipped reduction: the error names the build command with ``--refine``;
    another geometry is pointed to the Python call."""
    monkeypatch.setenv("COOPT_SOFT_FEM_CACHE", str(tmp_path))
    with pytest.raises(ConfigError, match=r"--mode-tol 0.0032 --hyper-tol 0.001 --refine 2 --p-max 240'"):
        B.load_reductions(M.LegGeometry(refine=2), p_max=240.0)
    with pytest.raises(ConfigError, match=r"build_reductions --preset accurate --refine 2 --p-max 250'"):
        B.load_reductions(M.LegGeometry(refine=2), p_max=250.0, preset=get_preset("accurate"))
    with pytest.raises(ConfigError, match=r"p_max 343.5 puts the top pressure at 343.5 sim kPa, but the refined leg"):
        B.load_reductions(M.LegGeometry(refine=2))
    with pytest.raises(ConfigError, match=r"for this geometry call .*build_reductions\(geom, ...\) from Python"):
        B.load_reductions(TINY)


def test_friction_terms_match_their_definition():
    """The compiled friction terms and their BLAS twin give ``C = sum_n [x_n; y_n]^T H_n [x_n; y_n]`` and
    ``C qd + sum_n [x_n; y_n]^T g_n``, for viscous tangents (``H = c I``) and anisotropic ones (Newton's),
    padding rows (``H = 0``) contributing nothing, also for a part with no touching node."""
    from coopt_soft_fem.fem.reduced_kernels import _friction_terms, _friction_terms_blas

    rng = np.random.default_rng(3)
    P, k, m = 3, 5, 6
    rxy, qd = rng.normal(size=(P, 2 * k, m)), rng.normal(size=(P, m))
    c = rng.uniform(0.1, 2.0, size=(P, k))
    c[1, 3:] = 0.0  # padding
    c[2] = 0.0  # a part that does not touch
    a = rng.normal(size=(P, k, 2, 2))
    aniso = np.einsum("pkij,pklj->pkil", a, a) * (c > 0)[:, :, None, None]  # symmetric PSD, 0 on padding
    cases = [(np.stack([c, 0 * c, c], axis=2), np.zeros((P, 2 * k))),
             (np.stack([aniso[..., 0, 0], aniso[..., 0, 1], aniso[..., 1, 1]], axis=2),
              rng.normal(size=(P, 2 * k)) * np.repeat(c > 0, 2, axis=1))]
    for hess, g in cases:
        want, want_q = np.zeros((P, m, m)), np.zeros((P, m))
        for p in range(P):
            for n in range(k):
                rows = rxy[p, 2 * n : 2 * n + 2]
                hn = np.array([[hess[p, n, 0], hess[p, n, 1]], [hess[p, n, 1], hess[p, n, 2]]])
                want[p] += rows.T @ hn @ rows
                want_q[p] += rows.T @ g[p, 2 * n : 2 * n + 2]
            want_q[p] += want[p] @ qd[p]
        for terms in (_friction_terms, _friction_terms_blas):
            ct, ctq = terms(rxy, hess, g, qd)
            assert np.abs(ct - want).max() < 1e-12 * np.abs(want).max()
            assert np.abs(ctq - want_q).max() < 1e-12 * np.abs(want_q).max()


def test_floor_contact_blas_matches_the_compiled_version():
    """Both implementations of the stacked normal contact agree on every output, with padding nodes
    (infinite rest height) and padding modes, parts touching at different node counts, and none."""
    from coopt_soft_fem.fem.reduced_kernels import _floor_contact, _floor_contact_blas

    rng = np.random.default_rng(4)
    P, n, m, size = 3, 12, 5, 14
    phz, phxy = rng.normal(size=(P, n, m)), rng.normal(size=(P, n, 2, m))
    rest_z = rng.uniform(-1.0, 1.0, size=(P, n))
    rest_z[0, 8:] = np.inf  # padding nodes of a part with fewer contact nodes
    phz[0, 8:], phxy[0, 8:] = 0.0, 0.0
    phz[2, :, 3:], phxy[2, :, :, 3:] = 0.0, 0.0  # a part with fewer modes
    index = rng.integers(0, size, size=(P, m))
    q, qd = 0.1 * rng.normal(size=size), rng.normal(size=size)
    for floor_z in (0.0, -50.0):  # some nodes touch; none does
        for stiffness in (3.0, 0.0):
            outs = [fn(q, qd, index, phz, phxy, rest_z, np.empty((P, m, 2)), floor_z, stiffness, 0.7, 0.01)
                    for fn in (_floor_contact, _floor_contact_blas)]
            assert outs[0][0] == outs[1][0] and (outs[0][0] == 0) == (floor_z < -10)
            for a, b in zip(outs[0][1:], outs[1][1:]):
                assert a.shape == b.shape
                assert np.abs(a - b).max(initial=0.0) <= 1e-12 * max(np.abs(a).max(initial=0.0), 1.0)


def test_arrow_solve_matches_dense_solve():
    """The block elimination (compiled Cholesky, batched LAPACK where a leg block or the Schur
    complement is not positive definite) and its LAPACK path alone solve the assembled symmetric arrow
    system, with positive definite and indefinite leg blocks and an indefinite Schur complement; a
    singular leg block comes out non-finite."""
    from coopt_soft_fem.fem.reduced_kernels import _arrow_solve, _arrow_solve_cholesky, _arrow_solve_lapack

    rng = np.random.default_rng(1)
    G, m, md, r = 3, 7, 5, 2
    u, vt = rng.normal(size=(G, m, r)), rng.normal(size=(G, r, md))
    cpl = np.matmul(u, vt)  # B (G, m, md)
    spd = rng.normal(size=(G, m, m))
    spd = np.matmul(spd, spd.transpose(0, 2, 1)) + 0.5 * np.eye(m)
    coupled = sum(cpl[g].T @ np.linalg.solve(spd[g], cpl[g]) for g in range(G))  # B^T L^-1 B
    spd_d = coupled + np.eye(md)  # Schur complement I: the whole system positive definite
    indefinite = spd - 3.0 * np.eye(m)  # off-diagonal pivots needed, Cholesky fails
    assert np.linalg.eigvalsh(indefinite).min() < 0 < np.linalg.eigvalsh(spd).min()
    rd, rl = rng.normal(size=md), rng.normal(size=(G, m))
    cpl_t = np.ascontiguousarray(cpl.transpose(0, 2, 1))
    solves = (_arrow_solve, _arrow_solve_lapack)
    # the last case's Schur complement is -I while its leg blocks are positive definite
    for dblk, lblk, cholesky_ok in ((spd_d, spd, True), (spd_d, indefinite, False), (coupled - np.eye(md), spd, False)):
        a = np.zeros((md + G * m,) * 2)
        a[:md, :md] = dblk
        for g in range(G):
            sl = slice(md + g * m, md + (g + 1) * m)
            a[sl, sl], a[sl, :md], a[:md, sl] = lblk[g], cpl[g], cpl[g].T
        want = np.linalg.solve(a, np.concatenate([rd, rl.ravel()]))
        assert _arrow_solve_cholesky(dblk, lblk, rd, rl, vt, u)[0] == cholesky_ok
        for solve in solves:
            xd, xl = solve(dblk, lblk, rd, rl, cpl_t, u, vt)
            assert np.abs(np.concatenate([xd, xl.ravel()]) - want).max() < 1e-10 * np.abs(want).max()
    singular = spd.copy()
    singular[1, :, 0] = singular[1, 0, :] = 0.0
    dblk = spd_d
    for solve in solves:
        assert not np.isfinite(np.concatenate(solve(dblk, singular, rd, rl, cpl_t, u, vt)[:1])).all()
