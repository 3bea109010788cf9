# A robot's answer to a WorldTick in lockstep mode, carrying the tick's commands.
#
# In lockstep the world applies only what the ack of the tick carries: the velocity command and the
# gripper requests of that tick, bound to the robot (robot_id, the topic's namespace) and the tick. A
# cmd_vel or gripper message (the robot still publishes both, for the record and for people) cannot
# move a robot nor count toward the handshake, whoever sent it; so DDS delivery order across topics
# does not matter either. Free-running, the world reads cmd_vel and gripper instead and ignores acks.

std_msgs/Header header          # stamp = sim time of the tick answered
uint32 robot_id
uint64 tick                     # the WorldTick.tick answered
float64 linear                  # m/s, the tick's velocity command (as published on cmd_vel)
float64 angular                 # rad/s
GripperCommand[] gripper        # the tick's gripper requests, in the order they apply
