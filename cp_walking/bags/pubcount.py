"""Run a node's ``main()`` while counting its published messages per topic (for tests/bench).

``python -m cp_walking.bags.pubcount OUT.json MODULE [node args...]`` wraps
``rclpy.publisher.Publisher.publish`` with a counter and writes ``{topic: count}`` to
``OUT.json`` when ``main()`` returns (SIGINT/SIGTERM included). It touches no node code; it
costs one dict update per publish.
"""

from __future__ import annotations

import importlib
import json
import sys
from collections import Counter
from pathlib import Path


def main() -> None:
    """Entry point; see the module docstring."""
    out, module, *rest = sys.argv[1:]
    from rclpy.publisher import Publisher

    counts: Counter[str] = Counter()
    names: dict[int, str] = {}
    original = Publisher.publish

    def publish(self: Publisher, msg: object) -> None:
        original(self, msg)
        key = id(self)
        name = names.get(key)
        if name is None:
            name = names[key] = self.topic_name
        counts[name] += 1

    Publisher.publish = publish  # type: ignore[method-assign]
    sys.argv = [module, *rest]
    try:
        importlib.import_module(module).main()
    finally:
        Path(out).write_text(json.dumps(dict(counts), indent=2) + "\n")


if __name__ == "__main__":
    main()
