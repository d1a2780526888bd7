"""YAML parsed once per text: a walk builds its stages from the same params and robot files
many times (one section per node and stage), and PyYAML's pure-Python parser costs about 10 ms
per file here (`cp-walking bench`: build_stages parsed 11 files before)."""

from __future__ import annotations

import copy
import functools
from typing import Any

import yaml


@functools.lru_cache(maxsize=32)
def _parse(text: str) -> Any:  # noqa: ANN401 - whatever the YAML holds
    return yaml.safe_load(text)


def parse_yaml(text: str) -> Any:  # noqa: ANN401 - whatever the YAML holds
    """``yaml.safe_load(text)`` of a file's text, parsed once per distinct text (the 32 newest
    are kept) and returned as a deep copy, so a caller may change it. Raises yaml.YAMLError
    as safe_load does."""
    return copy.deepcopy(_parse(text))
