"""The sole contact in physical units (sim_bridge/sole_contact.py): the thin-layer closed
forms, and the measurement of the package's contact against the same box with other
MuJoCo parameters."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cp_walking.description.robot import load_robot
from sim_bridge.sole_contact import rubber_pad_stiffness, sole_contact_stiffness


def test_a_rubber_pad_is_a_thin_elastic_layer() -> None:
    k_z, k_roll = rubber_pad_stiffness(0.2, 0.1, 0.005, 3e6)
    assert k_z == pytest.approx(3e6 * 0.2 * 0.1 / 0.005)  # E A / t
    assert k_roll == pytest.approx(3e6 * 0.2 * 0.1 ** 3 / 12 / 0.005)  # E I / t, long axis
    assert rubber_pad_stiffness(0.2, 0.1, 0.01, 3e6)[0] == pytest.approx(k_z / 2)


def _biped_with(tmp_path: Path, solref: str) -> Path:
    """The package's biped (YAML and MJCF copied) with the contact's solref changed."""
    desc = load_robot()
    folder = tmp_path / "biped"
    shutil.copytree(desc.path.parent, folder)
    xml = folder / desc.model_path.name
    text = xml.read_text()
    start = text.index('solref="', text.index("<default>")) + len('solref="')
    xml.write_text(text[:start] + solref + text[text.index('"', start):])
    return folder / desc.path.name


def test_the_biped_sole_is_stiff_and_a_softer_contact_measures_softer(tmp_path: Path) -> None:
    own = sole_contact_stiffness()
    assert 0.0 < own.penetration < 1e-5  # a few micrometres under 50 kg
    assert own.k_z == pytest.approx(50.0 * 9.81 / own.penetration, rel=1e-6)
    assert 1e5 < own.k_roll < 1e6
    soft = sole_contact_stiffness(str(_biped_with(tmp_path, "0.02 1")))
    assert soft.penetration > 5 * own.penetration
    assert soft.k_roll < own.k_roll / 5
    # the default-like time constant is about as stiff as a 5 mm rubber pad under the sole
    k_z, k_roll = rubber_pad_stiffness(0.2, 0.1, 0.005, 3e6)
    assert k_z / 3 < soft.k_z < 3 * k_z and k_roll / 3 < soft.k_roll < 3 * k_roll
