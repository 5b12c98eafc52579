"""The one ``key=value`` override syntax of the non-Hydra options."""

from __future__ import annotations

import pytest

from dhim.utils.config import ConfigError, parse_overrides


def test_overrides_are_one_dotlist_syntax():
    assert parse_overrides(["cone=pyramidal", "iterations=15", "impratio=1e-3", "foot_condim=3",
                            "terrain_collision_classes=[foot,trunk]", "nconmax=null", "use_graph=false"]) == {
        "cone": "pyramidal", "iterations": 15, "impratio": 0.001, "foot_condim": 3,
        "terrain_collision_classes": ["foot", "trunk"], "nconmax": None, "use_graph": False}
    assert parse_overrides(["protocol.start_rows=[0,1]", "protocol.seed=3", "treadmill.mode=twin"]) == {
        "protocol": {"start_rows": [0, 1], "seed": 3}, "treadmill": {"mode": "twin"}}
    assert parse_overrides(None) == {}
    for bad in ("cone", "=3"):
        with pytest.raises(ConfigError, match="expected key=value"):
            parse_overrides([bad])


def test_the_matrix_set_option_uses_it_and_refuses_a_bad_item(capsys):
    from dhim.matrix.cli import main

    with pytest.raises(SystemExit) as e:
        main(["--tension-demo", "--set", "suspension.pulley_friction_n"])
    assert e.value.code == 2 and "--set: expected key=value" in capsys.readouterr().err
    from dhim.matrix.config import load_matrix_cfg

    cfg = load_matrix_cfg(None, parse_overrides(["suspension.pulley_friction_n=0", "protocol.start_rows=[1]"]))
    assert cfg.suspension.pulley_friction_n == 0.0 and cfg.protocol.start_rows == [1]
