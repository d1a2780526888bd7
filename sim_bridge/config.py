"""Parameters of the simulated robot: the ``sim_bridge`` section of ``config/cp_walking.yaml``.

Pure (no rclpy, no mujoco): the sim bridge node declares these, the launcher validates them, and
the in-process loop reads the same section, so both simulate the same robot
(:func:`sim_bridge.physics.simulated_robot`) and sensors (:mod:`sim_bridge.sensor_model`).
"""

from __future__ import annotations

from cp_walking.core.control_rate import CONTROL_RATE_PARAM, SENSOR_RATE_PARAM
from cp_walking.core.params import ParamSpec
from sim_bridge.model_variant import MODEL_ERROR_PARAMS
from sim_bridge.plant import PLANT_PARAMS
from sim_bridge.sensor_model import SENSOR_PARAMS

LOCKSTEP, REALTIME = "lockstep", "realtime"

SIM_BRIDGE_PARAMS = (
    ParamSpec("mode", "str", "lockstep (step when the tick's command arrived) or realtime "
              "(wall-clock rate)", default=LOCKSTEP, choices=(LOCKSTEP, REALTIME)),
    ParamSpec("rate", "float", "physics rate [Hz]; must equal 1 / the MJCF timestep",
              default=1000.0, minimum=1.0, maximum=10000.0),
    ParamSpec("command_timeout", "float", "lockstep: wall time to wait for a tick's command "
              "before stepping with the held one [s]", default=0.5, minimum=1e-3, maximum=60.0),
    ParamSpec("command_extrapolation", "int", "realtime: a tick whose command has not arrived "
              "extrapolates the last two commands linearly for at most this many ticks, then "
              "holds (0 = hold at once, as ros2_control's forward command controller)",
              default=20, minimum=0, maximum=1000),
    ParamSpec("catch_up", "float", "realtime: a loop at most this far behind its deadlines "
              "steps the missed ticks back to back, so the average rate stays 'rate'; further "
              "behind it restarts its deadlines from now (a resync) [s]", default=0.01,
              minimum=0.0, maximum=1.0),
    ParamSpec("startup_timeout", "float", "lockstep: wall time to wait for the first command "
              "[s]", default=30.0, minimum=1e-3, maximum=600.0),
    ParamSpec("fall_height", "float", "pelvis height below which the robot has fallen [m] "
              "(ground truth flag)", default=0.45, minimum=0.0, maximum=2.0),
    ParamSpec("stop_on_fall", "bool", "stop stepping at the tick the robot fell (ground truth; "
              "it is published) and idle, as at max_ticks", default=True),
    ParamSpec("observers", "str_list", "nodes (by name) that must subscribe to "
              "/sim/ground_truth before tick 0 (the launcher sets itself and its recorder); "
              "another subscriber does not count; [''] = none", default=[""]),
    ParamSpec("joints", "str_list", "joint order of the position command; [''] = the robot "
              "YAML's order", default=[""]),
    ParamSpec("clock_rate", "float", "publication rate of /clock [Hz] of sim time (as Gazebo's "
              "publish_rate); control nodes read time from the message stamps; 1000.0 = every "
              "tick", default=100.0, minimum=1.0, maximum=10000.0),
    ParamSpec("max_ticks", "int", "stop stepping after this many ticks and idle until shut "
              "down (0 = run until shut down)", default=0, minimum=0, maximum=2**31 - 1),
    ParamSpec("world", "str", "world file with the terrain built into the model (stairs, "
              "slopes, blocks, boxes: resource/docs/terrain.md); empty = the flat floor",
              default=""),
    ParamSpec("stats_file", "str", "write run statistics (rate, timeouts, latency) as JSON "
              "here at exit; empty = none", default=""),
    ParamSpec("pushes", "str_list", "pushes from tick 0 on, each FX,FY,FZ@T:DURATION[:BODY] "
              "(force [N, world] on BODY, default pelvis, from sim time T [s] for DURATION [s]; "
              "cp-walking launch --push / --push-file set it, gait phases resolved to times); "
              "[''] = none (resource/docs/pushes.md)", default=[""]),
    ParamSpec("push_duration", "float", "duration of a push from the sim/push topic whose "
              "frame_id gives none [s]", default=0.1, minimum=1e-3, maximum=60.0),
    ParamSpec("max_push_force", "float", "a push (sim/push, or the pushes parameter) whose "
              "force is larger is rejected [N, norm]", default=2000.0, minimum=0.0,
              maximum=1e6),
    ParamSpec("max_push_duration", "float", "a push (sim/push, or the pushes parameter) that "
              "lasts longer is rejected [s]", default=5.0, minimum=1e-3, maximum=3600.0),
    ParamSpec("accept_commands_from", "str_list", "nodes besides this namespace's "
              "zmp_admittance_controller whose joint commands are taken (an external command "
              "source: a teleop, a ros2_control client); names relative to the namespace or "
              "absolute, fnmatch patterns allowed, '*' = anyone; [''] = none",
              default=[""]),
    ParamSpec("accept_pushes_from", "str_list", "nodes whose sim/push messages are taken "
              "(cp-walking launch --accept-pushes-from; '_ros2cli_*' for ros2 topic pub); "
              "names as accept_commands_from; [''] = none", default=[""]),
    CONTROL_RATE_PARAM,
    SENSOR_RATE_PARAM,
) + SENSOR_PARAMS + MODEL_ERROR_PARAMS + PLANT_PARAMS

