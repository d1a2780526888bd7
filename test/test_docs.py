"""The README is a front door, its pages' links resolve, and the pages' topic and parameter
tables match the code."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from cp_walking.app.live_view_node import CHANNELS, LIVE_VIEW_PARAMS
from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS
from cp_walking.ros import messages
from cp_walking.ros.bags.recorder_node import RECORDER_PARAMS

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "resource" / "docs"
README = (ROOT / "README.md").read_text()
#: the page with the topic, message and parameter tables
INTERFACE = (DOCS / "ros_interface.md").read_text()
#: the README's length limit: a front door, the reference lives in the pages
README_MAX_LINES = 300
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _section(node: str) -> str:
    """The parameter table of ``node``: from its bold name to the next bold name, on the
    page that holds it (ros_interface.md, or the page of the node's feature)."""
    for page in [INTERFACE, *(p.read_text() for p in sorted(DOCS.glob("*.md")))]:
        if (start := page.find(f"**`{node}`**")) >= 0:
            end = page.find("**`", start + 5)
            return page[start:] if end < 0 else page[start:end]
    raise AssertionError(f"no page has the parameter table of {node}")


def _anchors(markdown: str) -> set[str]:
    """GitHub's anchors of a page's headings."""
    heads = re.findall(r"^#{1,6} (.+)$", markdown, flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def test_the_readme_is_a_front_door() -> None:
    lines = README.count("\n")
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines (at most {README_MAX_LINES})"
    pages = {p.name for p in DOCS.glob("*.md")}
    linked = {Path(t.split("#")[0]).name for t in _LINK.findall(README)
              if t.startswith("resource/docs/")}
    assert pages <= linked, f"pages the README does not link: {sorted(pages - linked)}"


def test_every_link_of_the_readme_and_the_pages_resolves() -> None:
    """Relative links name an existing file, and an anchor one of its headings."""
    bad = []
    for page in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        for target in _LINK.findall(page.read_text()):
            if target.startswith(("http://", "https://")):
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                bad.append(f"{page.name}: {target} (no such file)")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file.read_text()):
                bad.append(f"{page.name}: {target} (no such heading)")
    assert not bad, bad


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
            assert f"| `{spec.name}` |" in table, f"{node}.{spec.name} missing from its table"


def test_every_topic_is_in_the_topic_table() -> None:
    for topic in messages.ALL_TOPICS:
        assert f"`{topic}`" in INTERFACE, f"topic {topic} missing from ros_interface.md"


def test_the_topic_table_names_each_topic_type() -> None:
    """The types column says what ``GRAPH_TYPES`` (what the nodes publish and bags record)
    says, as ``pkg/Type``."""
    from cp_walking.ros.bags.topics import GRAPH_TYPES

    rows = {line.split("|")[1].strip(): line.split("|")[2] for line in INTERFACE.splitlines()
            if line.startswith("| `")}
    for topic, msgtype in GRAPH_TYPES.items():
        pkg, _, name = msgtype.split("/")
        row = next(v for k, v in rows.items() if f"`{topic}`" in k)
        assert row.strip().startswith(f"{pkg}/{name}"), (topic, msgtype, row[:60])


def test_every_live_view_channel_is_in_its_table() -> None:
    table = (DOCS / "live_view.md").read_text()
    for channel in CHANNELS:
        assert f"| `{channel}` |" in table, f"live view channel {channel} missing from its page"


def test_no_file_holds_a_merge_conflict_marker() -> None:
    """A merge that left `<<<<<<<` / `>>>>>>>` lines behind (it happened once, in the README)."""
    root = ROOT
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


def test_the_parameter_tables_are_generated_from_the_code() -> None:
    """The pages' parameter tables equal what ``python -m cp_walking.app.param_docs --write``
    writes from the ParamSpecs and config/cp_walking.yaml."""
    from cp_walking.app import param_docs

    assert param_docs.stale_pages() == [], "run python -m cp_walking.app.param_docs --write"


def test_a_changed_parameter_makes_its_table_stale(tmp_path: Path, monkeypatch) -> None:
    import dataclasses
    import shutil

    from cp_walking.app import param_docs

    for page in ("ros_interface.md", "live_view.md"):
        shutil.copy(DOCS / page, tmp_path / page)
    tables = param_docs.node_params()
    first = tables["cp_controller"][0]
    tables["cp_controller"] = (dataclasses.replace(first, description="changed"),
                               *tables["cp_controller"][1:])
    monkeypatch.setattr(param_docs, "node_params", lambda: tables)
    stale = param_docs.stale_pages(tmp_path)
    assert len(stale) == 1 and stale[0].startswith("ros_interface.md:")
    assert param_docs.write_pages(tmp_path) == ["ros_interface.md"]
    assert param_docs.stale_pages(tmp_path) == []
