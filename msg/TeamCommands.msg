# The commands the world applied at one control tick, in one message: every active robot's velocity
# command and gripper requests, as its step_ack carried them (lockstep) or as its latest cmd_vel and
# gripper messages gave them (free-running). Published on /world/commands only when something subscribes
# (the recorder): the bag keeps one message per tick here instead of m step_acks, which then go to the
# world alone.

std_msgs/Header header          # stamp = sim time of the tick the commands answered, frame_id = "map"
uint64 tick                     # the WorldTick.tick answered
uint32[] robot_ids              # the robots commanded: the tick's active robots
float64[] linear                # m/s; linear[i] is robot robot_ids[i]'s
float64[] angular               # rad/s
GripperCommand[] gripper        # every request applied, in robot_ids order, then in the order they apply
