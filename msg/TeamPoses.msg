# Every active robot's pose at one world step, in one message. WorldTick carries it (the robots
# read it there: one delivery per robot per tick instead of m + 1), and /world/team_poses publishes
# it for tools; the m topics /robot_<id>/pose stay for tools and bags. The numbers equal those of
# the PoseStamped topics as received (yaw recovered from their quaternion), so either source gives
# the same commands.

std_msgs/Header header          # stamp = sim time of the step (the poses' stamp), frame_id = "map"
uint32[] robot_ids              # robots in the snapshot: the tick's active robots
float64[] x                     # m, map frame; x[i] is robot robot_ids[i]
float64[] y                     # m, map frame
float64[] yaw                   # rad, counter-clockwise from the map x axis (REP 103)
