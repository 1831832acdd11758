"""The package imports, registers its ids and exposes the exception tree."""

import gymnasium as gym

import m4diffuser


def test_scenes_presets_and_ids_are_listed():
    assert m4diffuser.scenes() == ["two_table", "kitchen"]
    assert m4diffuser.controller_presets() == ["baseline", "elim-slacks", "baseline-icn", "rem-qp"]
    for env_id in m4diffuser.ENVIRONMENTS:
        assert env_id in gym.registry


def test_exceptions_derive_from_m4derror():
    for error in (m4diffuser.ConfigError, m4diffuser.RenderError, m4diffuser.EpisodeError, m4diffuser.ActionError):
        assert issubclass(error, m4diffuser.M4DError)
    assert issubclass(m4diffuser.ActionError, ValueError)
    assert m4diffuser.M4DError.__module__ == "m4diffuser"
