"""A params file is parsed once per content (cp_walking.description.yaml_text): what the
stages read is still what the file holds now, and no caller can change another's copy."""

from __future__ import annotations

from pathlib import Path

import pytest

from cp_walking.core.errors import ParameterError
from cp_walking.core.params import DEFAULT_PARAMS_FILE, parsed_params_file
from cp_walking.description.yaml_text import parse_yaml


def test_an_edited_file_is_parsed_again(tmp_path: Path) -> None:
    f = tmp_path / "p.yaml"
    f.write_text("/**/n:\n  ros__parameters:\n    a: 1.0\n")
    assert parsed_params_file(f)["/**/n"]["ros__parameters"]["a"] == 1.0
    f.write_text("/**/n:\n  ros__parameters:\n    a: 2.0\n")
    assert parsed_params_file(f)["/**/n"]["ros__parameters"]["a"] == 2.0


def test_each_caller_gets_its_own_copy() -> None:
    first = parsed_params_file(DEFAULT_PARAMS_FILE)
    first.clear()
    assert parsed_params_file(DEFAULT_PARAMS_FILE)  # the cached parse was not emptied
    text = "a: [1, 2]\n"
    parse_yaml(text)["a"].append(3)
    assert parse_yaml(text) == {"a": [1, 2]}


def test_invalid_yaml_names_the_file_every_time(tmp_path: Path) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("a: [1, 2\n")
    for _ in range(2):  # an error is not cached as a result
        with pytest.raises(ParameterError, match="bad.yaml: not valid YAML"):
            parsed_params_file(f)
