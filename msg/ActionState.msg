# A robot's path-level action (a temporally abstract pick or sweep), published when it starts,
# when it ends and when it is aborted.

uint8 STATUS_STARTED=0
uint8 STATUS_COMPLETED=1
uint8 STATUS_ABORTED=2          # ended early: target taken or approached by another robot

std_msgs/Header header          # stamp = sim time of the event, frame_id = "map"
uint32 robot_id
string role                     # role under which the action was chosen
string action                   # e.g. "pick_single_closest_to_home", "sweep_closest_to_me"
uint32[] target_ids             # entity ids the action works on (1 for a pick of a single, 2 otherwise)
uint32 episode_index            # learning episode counter of this robot within the trial
uint32 trial_index              # trial (0-based)
uint8 status                    # one of STATUS_*
float64 last_reward             # reward of the previous episode (non-positive; time in s, negated)
bool filtered_by_higher_rank    # targets of higher-ranked robots were filtered out for this choice (eq. 9)
bool aborted_by_higher_rank     # aborted because a higher-ranked robot approached the target
