# A robot's request to the world simulator to grip or release entities.

uint8 GRIP=0                    # take the listed entities (they must be within reach)
uint8 RELEASE=1                 # put down everything carried at the current position
uint8 PUSH_START=2              # sweeper: start pushing the listed single
uint8 PUSH_END=3                # sweeper: stop pushing

std_msgs/Header header          # stamp = sim time of the request
uint32 robot_id
uint8 command                   # one of the constants above
uint32[] entity_ids             # entities concerned (empty for RELEASE and PUSH_END)
