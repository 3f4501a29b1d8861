"""Tokenizer spec version 2 (docs/FORMAT.md 2): the root height above the clip's floor, and
two contact channels first in every frame with only bins 0 and B-1; version 1 specs keep
reading and writing as they did."""

import json

import numpy as np
import pytest
from motion_fixtures import idle_ended_take

import dancelm_native as dn


def spec(root_height="absolute", contact=False, fitted_on=None):
    base = dn.default_spec_json(root_height=root_height, contact_channels=contact)
    return base if fitted_on is None else dn.fit_spec(base, fitted_on, 0.0)


def raised(clip, dy):
    trans = clip.trans.copy()
    trans[:, 1] += dy
    return dn.Clip(clip.fps, trans, clip.rotations)


@pytest.fixture(scope="module")
def take():
    """The self-made take, its pelvis bobbing by 4 cm while it dances (so the height
    channel has a range to bin)."""
    clip, parts = idle_ended_take(fps=30.0, dance_s=4.0)
    trans = clip.trans.copy()
    a, b = parts["dance"]
    trans[a:b, 1] -= 0.04 * np.sin(np.linspace(0, 8 * np.pi, b - a)) ** 2
    return dn.Clip(clip.fps, trans, clip.rotations)


def test_a_spec_without_the_new_fields_is_written_as_version_1():
    s = json.loads(spec())
    assert s["version"] == 1 and "root_height" not in s and "contact_channels" not in s
    assert dn.TOKENIZER_FORMAT_VERSION == 2
    v2 = json.loads(spec("floor", True))
    assert v2["version"] == 2 and v2["root_height"] == "floor" and v2["contact_channels"]
    tok = dn.Tokenizer(json.dumps(v2))
    assert json.loads(tok.spec_json()) == v2  # round trip
    assert (tok.root_height, tok.contact_channels, tok.spec_version) == ("floor", True, 2)


@pytest.mark.parametrize(
    "change,words",
    [
        (lambda s: s.update(root_height="floor"), ["version 1", "root_height"]),
        (lambda s: s.update(version=2), ["lacks", "root_height"]),
        (
            lambda s: s.update(version=2, root_height="ground", contact_channels=False),
            ["root_height", "'ground'"],
        ),
        (
            lambda s: s.update(
                version=2, root_height="floor", contact_channels=False, root_channels=False
            ),
            ["floor", "root_channels"],
        ),
    ],
)
def test_bad_version_2_fields_are_errors_naming_the_field(change, words):
    s = json.loads(spec())
    change(s)
    with pytest.raises(ValueError) as e:
        dn.Tokenizer(json.dumps(s))
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_contact_channels_come_first_with_a_fixed_range(take):
    tok = dn.Tokenizer(spec("floor", True, fitted_on=[take]))
    names = tok.channel_names
    assert names[:6] == [
        "contact.left_foot",
        "contact.right_foot",
        "root.heading_delta",
        "root.forward",
        "root.sideways",
        "root.height",
    ]
    assert names == dn.channel_names(tok.joints, True, True)
    ranges = json.loads(tok.spec_json())["channels"]
    assert [(r["lo"], r["hi"]) for r in ranges[:2]] == [(0.0, 1.0), (0.0, 1.0)]  # never fitted
    assert tok.joint_channels("pelvis") == [6, 7, 8]
    # a contact channel's range may not be anything else
    bad = json.loads(tok.spec_json())
    bad["channels"][1]["hi"] = 2.0
    with pytest.raises(ValueError, match="contact.right_foot"):
        dn.Tokenizer(json.dumps(bad))


def test_contact_labels_are_bins_0_and_last_and_decode_back_exactly(take):
    tok = dn.Tokenizer(spec("floor", True, fitted_on=[take]))
    values = tok.channel_values(take)
    labels = values[:, :2]
    assert set(np.unique(labels)) <= {0.0, 1.0}
    assert labels.mean() > 0.2  # the standing parts are in contact
    bins = tok.encode_frames(take)
    assert set(np.unique(bins[:, :2])) <= {0, tok.bins - 1}
    assert np.array_equal(bins[:, :2], np.where(labels > 0, tok.bins - 1, 0))
    ids = tok.encode(take)
    assert np.array_equal(tok.decode_contacts(ids), labels.astype(int))
    assert tok.quantization_report(take)["clamped_fraction"] < 0.01


def test_a_contact_channel_outside_its_two_bins_is_an_error_naming_the_token(take):
    tok = dn.Tokenizer(spec("floor", True, fitted_on=[take]))
    ids = tok.encode(take)
    P, tpf = tok.prefix_length, tok.tokens_per_frame
    bad = ids.copy()
    bad[P + 3 * tpf + 1] = 7
    with pytest.raises(ValueError) as e:
        tok.decode(bad)
    assert f"token {P + 3 * tpf + 1}" in str(e.value) and "contact.right_foot" in str(e.value)
    with pytest.raises(ValueError, match="no contact channels"):
        dn.Tokenizer(spec()).decode_contacts(dn.Tokenizer(spec()).encode(take))


def test_floor_heights_do_not_depend_on_where_the_floor_is(take):
    tok = dn.Tokenizer(spec("floor", True, fitted_on=[take]))
    up = raised(take, 1.2)
    assert tok.floor(up) == pytest.approx(tok.floor(take) + 1.2, abs=1e-9)
    a, b = tok.encode_frames(up), tok.encode_frames(take)
    height = tok.channel_names.index("root.height")
    others = [c for c in range(tok.channels) if c != height]
    assert np.array_equal(a[:, others], b[:, others])  # the contacts included
    # The height only up to rounding where a value lies on a bin edge.
    assert np.abs(a[:, height] - b[:, height]).max() <= 1
    assert (a[:, height] != b[:, height]).mean() < 0.02
    absolute = dn.Tokenizer(spec(fitted_on=[take]))
    assert tok.floor(take) != 0.0 and absolute.floor(take) == 0.0
    h = absolute.channel_names.index("root.height")
    assert (absolute.encode_frames(up)[:, h] == absolute.bins - 1).all()  # clamped at the top


def test_decoding_puts_the_dancer_back_on_the_given_floor(take):
    tok = dn.Tokenizer(spec("floor", True, fitted_on=[take]))
    up = raised(take, 1.2)
    ids = tok.encode(up)
    half_bin = max(
        (r["hi"] - r["lo"]) / tok.bins / 2 for r in json.loads(tok.spec_json())["channels"]
    )
    on_own_floor = tok.decode(ids, tok.start_state(up, 0))
    assert np.abs(on_own_floor.trans[:, 1] - up.trans[:, 1]).max() <= half_bin + 1e-9
    at_zero = tok.decode(ids)  # no floor given: the model's own, at 0
    shift = on_own_floor.trans[:, 1] - at_zero.trans[:, 1]
    assert np.allclose(shift, tok.floor(up))
    heading, x, z = dn.root_state_at(up, 0)
    assert tok.start_state(up, 0) == pytest.approx([heading, x, z, tok.floor(up)])
    # three values still mean (heading, x, z) on floor 0
    assert np.allclose(
        tok.decode(ids, (heading, x, z)).trans, tok.decode(ids, (heading, x, z, 0)).trans
    )


def test_controlled_root_channels_follow_the_contact_channels(take, tmp_path):
    from dancelm_tools.random_model import make_model

    path = tmp_path / "m.safetensors"
    make_model("frame-tiny", 0, str(path), spec("floor", True, fitted_on=[take]))
    model = dn.Model.load(str(path))
    report = model.score(take, first_joints=["root"])
    assert "contact" in report["per_joint_bits_per_frame"]
    assert "root" in report["per_joint_bits_per_frame"]
    tokens = model.generate(
        4,
        prompt=take.slice(0, 20),
        control=take,
        control_joints=["root"],
        seed=1,
        return_tokens=True,
    )[1][0]
    tok = model.tokenizer
    want = tok.encode_frames(take)[20:24, 2:6]
    got = tokens.reshape(4, tok.tokens_per_frame)[:, 2:6]
    assert np.array_equal(got, want)


def test_version_1_specs_keep_their_tokens(take):
    """A spec as older builds wrote it (no version 2 fields) gives the tokens it gave."""
    v1 = json.loads(spec(fitted_on=[take]))
    assert v1["version"] == 1
    tok = dn.Tokenizer(json.dumps(v1))
    assert tok.channels == 43 and tok.channel_names[0] == "root.heading_delta"
    values = tok.channel_values(take)
    assert np.allclose(values[:, 3], take.trans[: len(values), 1])  # absolute height
