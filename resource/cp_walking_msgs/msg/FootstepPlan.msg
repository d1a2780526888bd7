# The footstep plan (cp_walking footstep_planner, latched). Validated by every receiver with
# the rules of cp_walking.core.plan.footsteps (an invalid plan is ignored).
# header.stamp: when the planner published it; header.frame_id: the world frame.
# revision: 0 for the planner's plan; n > 0 for the cp_controller's n-th step adjustment
# (published the tick it is decided; the CP command names the revision each tick uses).
std_msgs/Header header
uint32 revision
FootPose initial_left
FootPose initial_right
float64 t_init          # [s] initial double support (CP shift onto the first stance foot)
float64 t_final         # [s] rest after the last step
float64 double_support  # [s] double-support transfer centred on each step switch (0: none)
Footstep[] steps
ComHeightKnot[] com_height  # empty: nominal CoM height throughout
