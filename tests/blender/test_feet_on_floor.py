"""Feet on the floor in Blender: the Sampling sub-panel's checkbox and the operators'
property (on by default) reach the sampler, and each variation's action keys the model's
contact frames as 0/1 custom properties of the armature."""

import numpy as np

FRAMES = 40


def test_feet_on_floor_reaches_the_sampler_and_keys_the_contacts(
    blender, addon_zip, contact_model, tmp_path
):
    r = blender.scenario(
        "feet_on_floor",
        {"zip": str(addon_zip), "model": str(contact_model), "frames": FRAMES},
        tmp_path,
    )
    assert r["panel_property"] == {"type": "BOOLEAN", "default": True, "name": "Feet on the floor"}
    assert r["operator_defaults"] == {"generate_continuation": True, "generate_from_panel": True}
    assert r["sampling_panel_draws_it"]
    on, off = r["runs"]["on"], r["runs"]["off"]
    for run in (on, off):
        assert run["ret"] == ["FINISHED"]
        assert run["object_has"] == [True, True]
        for name, keys in run["keys"].items():
            assert keys is not None, name
            assert keys["frames"] == list(range(25, 25 + FRAMES)), name
            assert set(keys["values"]) <= {0.0, 1.0}, name
            assert keys["constant"], name
    # The random model plants its feet now and then, and lifts them.
    values = [v for run in (on, off) for k in run["keys"].values() for v in k["values"]]
    assert 0.0 in values and 1.0 in values
    # On, the planted feet stay (the anchor exactly, the second foot within its IK error);
    # off, the same model's planted feet slide. The property reached the sampler.
    assert on["planted_speeds"] and off["planted_speeds"]
    assert np.median(on["planted_speeds"]) < 0.2 * np.median(off["planted_speeds"])
    assert np.median(on["planted_speeds"]) < 1e-3
    assert not np.allclose(on["pelvis"], off["pelvis"], atol=1e-4)
