# One foraging entity (object) on the field.

uint8 STATE_SINGLE=0      # lying alone on the field
uint8 STATE_CLUSTERED=1   # lying next to another entity (a cluster of two)
uint8 STATE_CARRIED=2     # held by a robot's gripper
uint8 STATE_DELIVERED=3   # released inside the home disc; removed from the field

uint32 id                 # entity id, unique within a trial, stable across trials of an experiment
geometry_msgs/Point position   # centre in the map frame, m (z = 0)
uint8 state               # one of STATE_*
uint32 cluster_id         # id of the entity it is clustered with (0 when not clustered)
uint32 carrier_id         # id of the robot carrying it (0 when not carried)
