"""The README's topic and parameter tables match the code."""

from __future__ import annotations

from pathlib import Path

from cp_walking.app.live_view_node import CHANNELS, LIVE_VIEW_PARAMS
from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS
from cp_walking.ros import messages
from cp_walking.ros.bags.recorder_node import RECORDER_PARAMS

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def _section(node: str) -> str:
    start = README.index(f"**`{node}`**")
    end = README.find("**`", start + 5)
    return README[start:] if end < 0 else README[start:end]


def test_every_parameter_is_in_its_node_table() -> None:
    from cp_walking.ros.node_params import node_params

    graph = node_params()  # the core tables plus robot and joints, as the nodes declare them
    assert set(graph["cp_controller"]) >= set(CP_CONTROLLER_PARAMS)
    for node, specs in (("footstep_planner", graph["footstep_planner"]),
                        ("state_estimator", graph["state_estimator"]),
                        ("cp_controller", graph["cp_controller"]),
                        ("zmp_admittance_controller", graph["zmp_admittance_controller"]),
                        ("sim_bridge", graph["sim_bridge"]),
                        ("recorder", RECORDER_PARAMS),
                        ("live_view", LIVE_VIEW_PARAMS)):
        table = _section(node)
        for spec in specs:
            assert f"| `{spec.name}` |" in table, f"{node}.{spec.name} missing from README"


def test_every_topic_is_in_the_topic_table() -> None:
    for topic in messages.ALL_TOPICS:
        assert f"`{topic}`" in README, f"topic {topic} missing from README"


def test_the_topic_table_names_each_topic_type() -> None:
    """The types column says what ``GRAPH_TYPES`` (what the nodes publish and bags record)
    says, as ``pkg/Type``."""
    from cp_walking.ros.bags.topics import GRAPH_TYPES

    rows = {line.split("|")[1].strip(): line.split("|")[2] for line in README.splitlines()
            if line.startswith("| `")}
    for topic, msgtype in GRAPH_TYPES.items():
        pkg, _, name = msgtype.split("/")
        row = next(v for k, v in rows.items() if f"`{topic}`" in k)
        assert row.strip().startswith(f"{pkg}/{name}"), (topic, msgtype, row[:60])


def test_every_live_view_channel_is_in_its_table() -> None:
    table = README[README.index("## Live view (Foxglove)"):README.index("## Bags (MCAP)")]
    for channel in CHANNELS:
        assert f"| `{channel}` |" in table, f"live view channel {channel} missing from README"


def test_no_file_holds_a_merge_conflict_marker() -> None:
    """A merge that left `<<<<<<<` / `>>>>>>>` lines behind (it happened once, in this README)."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    files = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True,
                           check=True).stdout.split()
    bad = []
    for name in files:
        path = root / name
        if path.suffix in {".png", ".mcap", ".db3"} or not path.is_file():
            continue
        try:
            lines = path.read_text().splitlines()
        except UnicodeDecodeError:
            continue
        bad += [f"{name}:{i + 1}" for i, line in enumerate(lines)
                if line.startswith(("<<<<<<< ", ">>>>>>> "))]
    assert not bad, bad
