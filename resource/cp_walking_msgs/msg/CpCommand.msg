# Output of the CP controller at one control tick (cp_walking cp_controller, 1 kHz).
# header.stamp: sim time of the tick it answers (tick k is k * 1 ms); header.frame_id: world.
# All points are on the ground plane (z = 0, ignored by the receivers).
uint8 PHASE_STANDING=0
uint8 PHASE_DOUBLE_SUPPORT=1
uint8 PHASE_SINGLE_SUPPORT=2
uint8 PHASE_FALLEN=3
uint8 SUPPORT_NONE=0
uint8 SUPPORT_LEFT=1
uint8 SUPPORT_RIGHT=2
uint8 SUPPORT_DOUBLE=3
uint8 SWING_NONE=0
uint8 SWING_ON_GROUND=1
uint8 SWING_SWINGING=2
uint8 SWING_LANDED=3

std_msgs/Header header
geometry_msgs/Point xi_d            # [m] reference CP (9)
geometry_msgs/Point xi_target       # [m] target CP (10)
geometry_msgs/Point zmp_desired     # [m] desired ZMP p_d of the CP law
geometry_msgs/Point zmp_projected   # [m] p_d projected onto the support polygon
float64 swing_phase                 # swing trajectory phase s in [0, 1]
int32 segment                       # CP reference segment index
int32 gait_step                     # step in progress (-1 standing or fallen)
int32 plan_revision                 # revision of the footstep plan this tick uses (0: planner's)
bool projected                      # the projection moved p_d
uint8 gait_phase                    # PHASE_*
uint8 support                       # SUPPORT_*: feet the plan lets carry the ZMP
uint8 swing                         # SWING_*: the swing foot's status
