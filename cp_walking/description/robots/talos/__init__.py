"""TALOS (PAL Robotics): ``robot.yaml`` and its model builder :mod:`.build_mjcf`, which makes
the MJCF on the user's machine from the URDF of the installed example-robot-data (neither the
URDF nor the MJCF is shipped: README.md here)."""
