"""The control core must not import rclpy (design rule: pure core, thin nodes)."""

import subprocess
import sys

CORE_MODULES = [
    "cp_walking",
]


def test_importing_core_does_not_import_rclpy():
    code = (
        "import sys, importlib, pkgutil, cp_walking\n"
        "skip = {'cp_walking.nodes', 'cp_walking.bags', 'cp_walking.bootstrap'}\n"
        "for m in pkgutil.iter_modules(cp_walking.__path__, 'cp_walking.'):\n"
        "    if m.name in skip or m.name.startswith('cp_walking.launch'):\n"
        "        continue\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(n for n in sys.modules if n == 'rclpy' or n.startswith('rclpy.'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"core modules imported rclpy: {out.stdout}"
