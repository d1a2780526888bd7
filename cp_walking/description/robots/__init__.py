"""The package's robots, one folder each: ``<name>/robot.yaml`` (cp_walking.description.robot)
and its MJCF, or the Python model builder that makes the MJCF on the user's machine."""
