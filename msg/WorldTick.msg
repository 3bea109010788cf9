# Lockstep control tick, published by the world simulator after the tick's /clock and (when they
# changed) /world/entities. It carries the team's pose snapshot and, at a tick where the entities
# changed, their new list, so a robot needs one message per tick: it computes its command for the
# tick from the snapshot and the entity list the tick names, then answers with a StepAck; the world
# advances only when every active robot answered.

std_msgs/Header header          # stamp = sim time of the tick (the poses carry the same stamp)
uint32 trial_index              # trial (0-based) the tick belongs to
uint64 tick                     # tick counter since the world started (monotonic across trials)
int64 entities_stamp_ns         # header stamp (ns of sim time) of the latest /world/entities message
uint32[] active_robot_ids       # robots the world still steps; poses of these carry this stamp
bool trial_running              # false between trials (robots hold still and keep answering)
TeamPoses poses                 # the active robots' poses at this tick (as /world/team_poses)
Entity[] entities               # the list stamped entities_stamp_ns when it changed at this tick (as
                                # /world/entities carries it), else empty
