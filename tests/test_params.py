"""Module parameters from YAML."""

import pytest

from m2r_gym import ConfigError, ModuleParams, default_params


def test_default_file_matches_spec_values():
    p = default_params()
    assert (p.d, p.ua.mass, p.ub.mass, p.torque_limit, p.armature, p.damping) == (0.05, 0.3, 0.2, 10.0, 0.005, 0.05)
    assert p.ua.com == (-0.015, 0.0, 0.0) and p.ub.box == (0.06, 0.08, 0.08)
    # box inertia, m/12·(b²+c²) for the 0.07×0.10×0.10 Ua block
    assert p.ua.inertia[0] == pytest.approx(0.3 / 12 * (0.01 + 0.01))
    assert ModuleParams.from_dict(p.to_dict()) == p


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("d: 0.05\nmass: 3", r"unknown key 'mass'"),
        ("d: fifty", r"\.d: expected a number, got str"),
        ("ua: {mass: 0.3, com: [0, 0], box: [0.1, 0.1, 0.1]}", r"ua\.com: expected 3 numbers, got 2"),
        ("ua: {mass: 0.3, box: [0.1, 0.1, 0.1]}", r"ua: missing required key 'com'"),
        ("torque_limit: -1", r"torque_limit: must be positive"),
        ("damping: .nan", r"damping: expected a finite number"),
        ("collision_half: 0.06", r"collision_half: must not exceed d"),
        ("d: [0.05", r"malformed YAML"),
        ("- 1\n- 2", r"expected a mapping, got list"),
    ],
)
def test_bad_yaml_names_the_field(tmp_path, text, pattern):
    path = tmp_path / "module.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=pattern) as info:
        ModuleParams.from_yaml(path)
    assert "\n" not in str(info.value)


def test_partial_file_keeps_defaults(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("d: 0.06\ntorque_limit: 5\n")
    p = ModuleParams.from_yaml(path)
    assert (p.d, p.torque_limit, p.ua) == (0.06, 5.0, default_params().ua)
