# One planned step: the swing foot `side` moves to the world foothold (x, y, yaw) [m, m, rad]
# during a single-support phase of `duration` [s]; the other foot is the stance foot.
# z [m], roll, pitch [rad]: the foothold's height and inclination (3D footholds, issue 21;
# 0 on the flat floor; bags recorded before read with 0).
uint8 LEFT=0
uint8 RIGHT=1

uint8 side
float64 x
float64 y
float64 yaw
float64 duration
float64 z
float64 roll
float64 pitch
