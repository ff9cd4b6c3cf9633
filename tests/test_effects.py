"""Only the effects a scene calls for are built, and the run says which."""
from __future__ import annotations

import numpy as np

import tbbm.reference.engine as reference
from tbbm.scene.effects import active_effects, bond_pairs
from tbbm.scene import scene_from_dict
from tbbm.cases.verify import beam_scene


def two_spheres(**bond):
    return scene_from_dict({
        "simulation": {"steps": 10, "gravity": [0.0, 0.0, -9.81]},
        "bond": {"contact_radius_multiplier": 1.1, **bond},
        "particle_material": {"rolling_friction": 0.1},
        "particles": [{"pos": [0.0, 0.0, 0.0], "radius": 1e-3}, {"pos": [2.1e-3, 0.0, 0.0], "radius": 1e-3},
                      {"pos": [0.0, 0.0, 1.9e-3], "radius": 1e-3}],
    })


def test_beam_needs_bonds_damping_and_loads_only():
    scene = beam_scene(5)
    effects = active_effects(scene, bond_pairs(scene))
    assert effects == {"bonds": True, "breakage": False, "contacts": False, "rolling_friction": False,
                       "damping": True, "gravity": False, "external_loads": True, "walls": False}


def test_bonding_by_eta_and_contacts_for_touching_unbonded_pairs():
    scene = two_spheres(pairs=[[0, 1]])
    effects = active_effects(scene, bond_pairs(scene))
    # particles 0 and 2 overlap without a bond: contacts (and rolling friction) are needed
    assert effects["contacts"] and effects["rolling_friction"] and effects["gravity"]
    assert not effects["breakage"] and not effects["damping"]
    auto = two_spheres()
    assert bond_pairs(auto).tolist() == [[0, 1], [0, 2]]  # 2.1 mm <= 1.1 x 2 mm; 1.9 mm too
    assert not active_effects(auto, bond_pairs(auto))["contacts"]


def test_finite_strength_turns_on_breakage_and_contacts():
    scene = two_spheres(tensile_strength=1e6)
    effects = active_effects(scene, bond_pairs(scene))
    assert effects["breakage"] and effects["contacts"]


def test_contacts_off_builds_no_contact_detection():
    scene = two_spheres(tensile_strength=1e6)
    scene.simulation["contacts"] = "off"
    prep = reference.prepare(scene)
    assert not prep.effects["contacts"]
    # no Rayleigh step either: nothing of the contact law enters the run
    assert np.isinf(prep.time_steps["rayleigh"])


def test_beam_run_builds_no_breakage_check_and_no_contact_detection(monkeypatch):
    """The reference engine must not evaluate what the scene does not call for: with infinite
    strengths the failure criteria are never computed, and with contacts off no contact search
    runs. Both are replaced by functions that fail the test if called."""
    import tbbm.reference.bond as bond_module

    def must_not_run(*args, **kwargs):
        raise AssertionError("called although the scene does not need it")

    monkeypatch.setattr(bond_module, "failure_mode", must_not_run)
    monkeypatch.setattr(reference, "candidate_pairs", must_not_run)
    summary = reference.run(beam_scene(3, steps=200, every=100))
    assert summary["steps"] == 200
    assert not summary["active_effects"]["breakage"] and not summary["active_effects"]["contacts"]
