# A robot's answer to a WorldTick in lockstep mode. The counts let the world wait until it has
# received every cmd_vel and gripper request the robot sent for this tick, whatever the order in
# which DDS delivers the three topics.

std_msgs/Header header          # stamp = sim time of the tick answered
uint32 robot_id
uint64 tick                     # the WorldTick.tick answered
uint64 cmd_vel_count            # cmd_vel messages this robot has published since it started
uint64 gripper_count            # gripper requests this robot has published since it started
