"""The model files: Menagerie conventions and the published numbers they must reproduce."""

import mujoco
import numpy as np
import pytest

from uuv_mujoco.plant.model_file import MODELS_DIR, VEHICLES, compile_scene, load_vehicle

# Published totals (vehicles.md, the models' READMEs): M = m_RB + m_A, J = J_RB + J_A.
PUBLISHED = {
    "bluerov2_heavy": {"M": [19.86, 20.62, 32.18], "J": [0.449, 0.365, 0.592]},
    "remus100": {"M": [31.41, 65.98, 65.98], "J": [0.247, 8.33, 8.33]},
}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_M_and_J_equal_the_published_totals(vehicle):
    p = load_vehicle(vehicle)
    # the published numbers have 3-4 significant digits: agreement to half a unit in the last
    np.testing.assert_allclose(p.M, PUBLISHED[vehicle]["M"], atol=0.005)
    np.testing.assert_allclose(p.J, PUBLISHED[vehicle]["J"], atol=0.0005)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_vehicle_file_stands_alone_and_every_element_is_named(vehicle):
    alone = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / f"{vehicle}.xml"))
    scene = compile_scene(vehicle)
    for model in (alone, scene):
        for kind, n in (("body", model.nbody), ("geom", model.ngeom), ("site", model.nsite),
                        ("actuator", model.nu), ("sensor", model.nsensor), ("jnt", model.njnt)):
            for i in range(1 if kind == "body" else 0, n):  # body 0 is the world
                name = getattr(model, kind)(i).name
                assert name, f"{vehicle}: {kind} {i} has no name"
    assert (MODELS_DIR / vehicle / "README.md").is_file()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_scene_is_neutrally_buoyant_water(vehicle):
    m = compile_scene(vehicle)
    assert m.opt.density == 1000.0 and m.opt.viscosity == 0.0
    np.testing.assert_array_equal(m.opt.gravity, 0.0)  # weight and buoyancy cancel at the CG
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == 0.01
