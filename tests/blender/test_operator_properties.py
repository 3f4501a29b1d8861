"""Random settings survive the operator (property-based, hypothesis): a handful of settings
drawn at random (frames, variations, controlled joints known and unknown, temperature 0 to
large, top-k and top-p at their edges, conditions known and unknown, seeds, threads), run
by dancelm.generate_continuation in one Blender session (scenarios/operator_properties.py):
each finishes with finite keys or reports an error that leaves the actions as they were."""

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

case = st.fixed_dictionaries(
    {
        "frames": st.one_of(st.integers(1, 24), st.sampled_from([0])),
        "variations": st.one_of(st.integers(1, 3), st.sampled_from([65])),
        "controlled": st.sampled_from(["", "left_shoulder,left_elbow", "root", "left_wing"]),
        "temperature": st.sampled_from([0.0, 0.5, 1.0, 1e6, -1.0, "nan"]),
        "top_k": st.sampled_from([0, 1, 300]),
        "top_p": st.sampled_from([1.0, 1e-9, 0.5]),
        "genre": st.sampled_from(["", "salsa", "polka"]),
        "seed": st.integers(0, 2**31 - 1),
        "threads": st.sampled_from([1, 2]),
    }
)


@settings(
    max_examples=1,
    deadline=None,
    database=None,
    phases=[Phase.generate],
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(cases=st.lists(case, min_size=6, max_size=6))
def test_random_settings_finish_or_report(blender, addon_zip, tiny_model, tmp_path, cases):
    r = blender.scenario(
        "operator_properties",
        {"zip": str(addon_zip), "model": str(tiny_model), "cases": cases},
        tmp_path,
    )
    for c, outcome in zip(cases, r["outcomes"]):
        assert outcome["finite"], (c, outcome)
        assert outcome["unchanged_on_error"], (c, outcome)
        if "error" in outcome:
            assert outcome["new_actions"] == 0, (c, outcome)
            continue
        assert outcome["ret"] == ["FINISHED"], (c, outcome)
        assert outcome["new_actions"] == c["variations"], (c, outcome)
        bad = (
            c["frames"] < 1
            or c["variations"] > 64
            or c["controlled"] == "left_wing"
            or c["genre"] == "polka"
            or c["temperature"] == "nan"
            or (isinstance(c["temperature"], float) and c["temperature"] < 0)
        )
        assert not bad, (c, outcome)  # a bad setting must not finish
