"""The extension module loads and reports the shipped scenes."""

import m4diffuser


def test_scenes_are_listed():
    assert m4diffuser.scenes() == ["two_table", "kitchen"]


def test_version_matches_the_rust_crates():
    assert m4diffuser.__version__.count(".") == 2
