# A robot's role-level decision and what it was based on, published at every role choice.

std_msgs/Header header          # stamp = sim time of the choice, frame_id = "map"
uint32 robot_id
string robot_type               # "P2" or "S_P1"
uint32 rank                     # task-force rank, 1 = highest
string role                     # "picker" or "sweeper"
string[] role_names             # order of the two arrays below
float64[] role_q_values         # Q^(r)(s, role), s of the abstract state below (time-based reward, s)
float64[] role_probabilities    # Boltzmann probabilities used for the choice, sum to 1
float64 temperature             # Boltzmann temperature tau at the choice
# Abstract state s = {g, c, n(P2), n(S_P1), mu} of eq. 6
uint32 singles                  # g: single entities on the field
uint32 clusters                 # c: clusters on the field
uint32 active_p2                # n(P2): P2 robots still active
uint32 active_s_p1              # n(S_P1): S_P1 robots still active
bool higher_rank_competing      # mu: a higher-ranked robot is active and competing
uint32 state_index              # the state's index in the learner's table encoding
