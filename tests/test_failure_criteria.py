"""The yarn failure criteria (taichifab/failure.py, target.meso.failure) read what they say, checked
against the Cauchy stress of the same state computed independently here (numpy, an orthonormal
frame of the deformed plane, from the element's own nodal-force densities dW/dp, dW/dq): under
stretch the nominal stresses (Cauchy's times the other axis' stretch, the same when pulled along
one axis); under in-plane shear the max_principal criterion reads the convected G12 gamma,
1 / sqrt(1 - gamma^2) above the Cauchy principal stress, and can erode an element by shear alone,
which the fibre criteria never do."""

import dataclasses

import numpy as np
import pytest

from conftest import tiny_scene

# (stretch of a, stretch of b, cos of the angle between the stretched axes): the states checked
STATES = [(1.03, 1.0, 0.0), (1.0, 1.02, 0.0), (1.02, 1.01, 0.0), (1.0, 1.0, 0.1), (1.0, 1.0, 0.3),
          (1.0, 1.0, -0.5), (1.01, 1.0, 0.2), (1.0, 0.98, 0.15)]


def _points(material, states):
    """The element point function on each state: (dW/dp, dW/dq, measure) per criterion."""
    from taichifab.backend import ti
    from taichifab.elements.membrane import fibre_point
    from taichifab.failure import FAILURE_CRITERIA
    from taichifab.materials.table import MaterialTable

    records = [dataclasses.replace(material, failure=name) for name in FAILURE_CRITERIA]
    table = MaterialTable(records)
    n, n_mat = len(states), len(records)
    p_in = ti.Vector.field(3, ti.f64, shape=n)
    q_in = ti.Vector.field(3, ti.f64, shape=n)
    pa_out = ti.Vector.field(3, ti.f64, shape=(len(records), n))
    pb_out = ti.Vector.field(3, ti.f64, shape=(len(records), n))
    measure = ti.field(ti.f64, shape=(len(records), n))
    p_np, q_np = [], []
    for la, lb, cos in states:
        sin = np.sqrt(1.0 - cos * cos)
        p_np.append([la, 0.0, 0.0])
        q_np.append([lb * cos, lb * sin, 0.0])
    p_in.from_numpy(np.array(p_np))
    q_in.from_numpy(np.array(q_np))

    @ti.kernel
    def run():
        for i_m, i in ti.ndrange(n_mat, n):
            pa, pb, w, m = fibre_point(table, i_m, ti.cast(p_in[i], ti.f64), ti.cast(q_in[i], ti.f64))
            pa_out[i_m, i] = pa
            pb_out[i_m, i] = pb
            measure[i_m, i] = m

    run()
    return np.array(p_np), np.array(q_np), pa_out.to_numpy(), pb_out.to_numpy(), measure.to_numpy()


@pytest.fixture(scope="module")
def yarn():
    from taichifab.backend import init
    from taichifab.config import load_config
    from taichifab.homogenise import yarn_material

    init("cpu", "f64")
    return yarn_material(load_config(None, []).scene.target.fabric)


@pytest.mark.parametrize("fibre_axes", [1, 2], ids=["yarn", "membrane"])
def test_criteria_against_the_cauchy_stress_of_the_same_state(yarn, fibre_axes):
    """fibre_axes 1: a yarn element (axis a along the yarn, b across its width); 2: a membrane
    (warp and weft), the same elastic law."""
    from taichifab.failure import FAILURE_IDS

    assert yarn.fibre_axes == 1  # what the yarn material is built with
    p, q, pa, pb, measure = _points(dataclasses.replace(yarn, fibre_axes=fibre_axes), STATES)
    for i, (la, lb, cos) in enumerate(STATES):
        # Cauchy stress in the deformed plane: sigma = (dW/dp (x) p + dW/dq (x) q) / J, J = |p x q|
        # (the membrane's area ratio; the force densities are per reference area)
        k = FAILURE_IDS["max_principal"]
        J = np.linalg.norm(np.cross(p[i], q[i]))
        sigma = (np.outer(pa[k, i], p[i]) + np.outer(pb[k, i], q[i]))[:2, :2] / J
        assert np.allclose(sigma, sigma.T, atol=1e-6 * np.abs(sigma).max())  # frame invariant: symmetric
        cauchy_max = np.linalg.eigvalsh(0.5 * (sigma + sigma.T)).max()
        # the along-yarn stresses: the tension each stretched axis carries, per its current length
        e_a = p[i] / la
        if cos == 0.0:  # stretch only: the nominal stresses, Cauchy's times the other axis' stretch
            nominal_a, nominal_b = sigma[0, 0] * lb, sigma[1, 1] * la
            assert measure[k, i] == pytest.approx(max(nominal_a, nominal_b), rel=1e-9)
            fibre = nominal_a if fibre_axes == 1 else max(nominal_a, nominal_b)
            assert measure[FAILURE_IDS["fibre_stress"], i] == pytest.approx(fibre, rel=1e-9, abs=1e-6)
            if la == 1.0 or lb == 1.0:  # pulled along one axis: the Cauchy stress itself
                assert measure[k, i] == pytest.approx(cauchy_max, rel=1e-9)
        elif la == lb == 1.0:  # pure shear: the convected measure reads G12 gamma, 1/J above Cauchy
            assert measure[k, i] == pytest.approx(yarn.G12 * abs(cos), rel=1e-9)
            assert cauchy_max == pytest.approx(yarn.G12 * abs(cos) * np.sqrt(1 - cos * cos), rel=1e-9)
            assert measure[FAILURE_IDS["fibre_stress"], i] == pytest.approx(0.0, abs=1e-6 * yarn.G12)
        else:  # shear with stretch: apart by no more than the two effects above together
            bound = 1.0 / np.sqrt(1.0 - cos * cos) - 1.0 + max(la, lb) - 1.0
            assert abs(measure[k, i] / cauchy_max - 1.0) <= bound
        # fibre_strain: the engineering strain along the yarn (a yarn), or the larger of warp and weft
        strain = la - 1.0 if fibre_axes == 1 else max(la, lb) - 1.0
        assert measure[FAILURE_IDS["fibre_strain"], i] == pytest.approx(strain, abs=1e-12)
        # fibre_stress under stretch along a alone: the tension along a
        if cos == 0.0 and lb == 1.0:
            assert measure[FAILURE_IDS["fibre_stress"], i] == pytest.approx(np.dot(pa[k, i], e_a), rel=1e-9)


def test_shear_alone_erodes_under_max_principal_only(yarn):
    """The largest angle change the yarn takes before max_principal erodes it, against the fibre
    criteria, which take any shear."""
    from taichifab.failure import FAILURE_IDS

    cos_fail = yarn.strength / yarn.G12  # G12 gamma = strength
    assert 0.0 < cos_fail < 1.0  # the default yarn's shear can reach its strength: about 9 degrees
    states = [(1.0, 1.0, 0.99 * cos_fail), (1.0, 1.0, 1.01 * cos_fail), (1.0, 1.0, 0.6)]
    *_, measure = _points(yarn, states)
    limit = {name: (yarn.failure_strain if name == "fibre_strain" else yarn.strength) for name in FAILURE_IDS}
    fails = {name: [bool(measure[k, i] >= limit[name]) for i in range(len(states))] for name, k in FAILURE_IDS.items()}
    assert fails["max_principal"] == [False, True, True]
    assert fails["fibre_stress"] == [False, False, False]
    assert fails["fibre_strain"] == [False, False, False]
    assert fails["fibre_stress_gauge"] == [False, False, False]  # what each of its elements reads


def test_fibre_strain_limit_is_the_strain_at_the_strength(yarn):
    """A yarn pulled alone to MembraneProps.failure_strain carries exactly the strength, with and
    without a crimp toe (both branches of the toe)."""
    from taichifab.failure import FAILURE_IDS

    for toe in (0.0, 0.004, 0.2):
        material = dataclasses.replace(yarn, toe_strain=toe)
        eps_f = material.failure_strain
        *_, measure = _points(material, [(1.0 + eps_f, 1.0, 0.0)])
        assert measure[FAILURE_IDS["fibre_stress"], 0] == pytest.approx(material.strength, rel=1e-9)
    assert dataclasses.replace(yarn, strength=None).failure_strain is None


def test_the_scene_key_picks_the_criterion_and_bad_values_are_named():
    from taichifab.build.materials import target_yarn
    from taichifab.config import load_config
    from taichifab.errors import ConfigError

    scene = tiny_scene("target.model=meso", "target.meso.failure=fibre_strain").scene
    assert target_yarn(scene.target).failure == "fibre_strain"
    assert target_yarn(tiny_scene("target.model=meso").scene.target).failure == "fibre_stress_gauge"  # the default
    with pytest.raises(ConfigError, match=r"target\.meso\.failure.*max_principal.*fibre_stress.*fibre_strain"):
        load_config(None, ["target.meso.failure=shear"])
