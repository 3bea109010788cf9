# Start and end of a trial, and the end of the run, published by the world simulator.

uint8 EVENT_START=0
uint8 EVENT_END=1
uint8 EVENT_RUN_END=2           # every trial is done and the world exits: robots exit too (published once, last)

std_msgs/Header header          # stamp = sim time of the event
string experiment               # experiment name (scenario and seed)
uint32 trial_index              # 0-based (EVENT_RUN_END: the number of trials run)
uint8 event                     # EVENT_START, EVENT_END or EVENT_RUN_END
float64 start_time              # sim time the trial started, s
float64 completion_time         # team completion time (last delivery - start), s; 0 at start
bool completed                  # all entities delivered (false when ended by timeout or fault)
uint32[] active_robot_ids       # robots active at the event
