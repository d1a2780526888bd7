# Estimated robot state of one control tick (cp_walking state_estimator, 1 kHz).
# header.stamp: sim time of the tick (tick k is k * 1 ms, exact); header.frame_id: world.
# Planar quantities (cp, zmp, moment_terms) have z = 0 (ignored by the receivers).
uint8 CONTACT_NONE=0
uint8 CONTACT_LEFT=1
uint8 CONTACT_RIGHT=2
uint8 CONTACT_DOUBLE=3

std_msgs/Header header
geometry_msgs/Point com               # [m] centre of mass, world
geometry_msgs/Vector3 com_vel         # [m/s]
geometry_msgs/Point cp                # [m] capture point xi = c + c_dot / omega (z = 0)
float64 omega                         # [1/s] sqrt(g / z) (eq. 2)
geometry_msgs/Point zmp               # [m] measured ZMP on the ground (z = 0)
geometry_msgs/Vector3 force           # [N] total ground reaction force, world
float64 z_ddot                        # [m/s^2] F_z / m - g
geometry_msgs/Vector3 moment_terms    # [N m] multi-body terms of (13) about x, y (z = 0)
SolePose left_foot                    # estimated sole poses
SolePose right_foot
float64 tilt                          # [rad] pelvis tilt from the vertical, the IMU's attitude
                                      # (before the stance-foot correction): fall detection
bool zmp_valid                        # the measured ZMP is defined (enough vertical load)
uint8 contact                         # CONTACT_*: feet in contact
bool anchor_left                      # the kinematic chain is anchored at the left foot
