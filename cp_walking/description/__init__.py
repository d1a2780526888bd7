"""The robot description that both the core and the simulator read: the one MJCF (MuJoCo
simulates it, pinocchio models it) and the names the rest of the package relies on."""

from pathlib import Path

#: the biped's MJCF
MODEL_PATH = Path(__file__).resolve().parent / "robots" / "biped" / "biped.xml"
SIDES: tuple[str, str] = ("left", "right")
#: the leg joints in the MJCF's (and the commands') order
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{side}_{j}" for side in SIDES
    for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"))
